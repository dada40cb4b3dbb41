"""Installs clients/ alone into a throwaway venv and imports it, proving a robot needs no torch or mujoco."""

from __future__ import annotations

import subprocess
import sys
import tempfile
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PROBE = """
import sys
import dexgrasp_client
from dexgrasp_client import codec, robot
from dexgrasp_client.v1 import controller_pb2_grpc, orchestrator_pb2_grpc
heavy = sorted(m for m in ("torch", "mujoco", "services", "sim_robot", "cv2") if m in sys.modules)
assert not heavy, f"the client imported {heavy}"
for name in ("torch", "mujoco"):
    try:
        __import__(name)
    except ImportError:
        pass
    else:
        raise SystemExit(f"{name} is installed in the client-only environment")
print("dexgrasp-client installs and imports alone")
"""


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        venv.create(tmp, with_pip=True)
        py = str(Path(tmp) / "bin" / "python")
        subprocess.run([py, "-m", "pip", "install", "-q", str(ROOT / "clients")], check=True)
        subprocess.run([py, "-c", PROBE], check=True, cwd=tmp)
    return 0


if __name__ == "__main__":
    sys.exit(main())
