"""Generates the Python protobuf/gRPC code of protos/dexgrasp/v1 into clients/dexgrasp_client/v1.

    python protos/generate.py          # rewrite the checked-in generated code
    python protos/generate.py --check  # exit 1 if the checked-in code drifted from the .proto files

The generated modules live in the client package so that a robot installs the contracts without the
services. protoc writes absolute imports (`from dexgrasp.v1 import common_pb2`) that would need a top-level
`dexgrasp` package; they are rewritten to relative imports, the only change made to protoc's output.
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
from pathlib import Path

PROTO_ROOT = Path(__file__).resolve().parent
PROTO_DIR = PROTO_ROOT / "dexgrasp" / "v1"
OUT_DIR = PROTO_ROOT.parent / "clients" / "dexgrasp_client" / "v1"
_ABSOLUTE_IMPORT = re.compile(r"^from dexgrasp\.v1 import (\w+_pb2)", re.MULTILINE)
_INIT = '"""Generated from protos/dexgrasp/v1 by `python protos/generate.py`; do not edit."""\n'


def generate() -> dict[str, str]:
    """Runs protoc and returns {file name: contents} of the generated modules."""
    import grpc_tools
    from grpc_tools import protoc

    include = Path(grpc_tools.__file__).parent / "_proto"
    protos = sorted(str(p.relative_to(PROTO_ROOT)) for p in PROTO_DIR.glob("*.proto"))
    with tempfile.TemporaryDirectory() as tmp:
        args = ["protoc", f"-I{PROTO_ROOT}", f"-I{include}", f"--python_out={tmp}", f"--pyi_out={tmp}",
                f"--grpc_python_out={tmp}", *protos]
        if protoc.main(args) != 0:
            raise RuntimeError(f"protoc failed: {' '.join(args)}")
        files = {"__init__.py": _INIT}
        for path in sorted((Path(tmp) / "dexgrasp" / "v1").iterdir()):
            files[path.name] = _ABSOLUTE_IMPORT.sub(r"from . import \1", path.read_text())
    return files


def drift(files: dict[str, str]) -> list[str]:
    """Names of generated files that differ from, or are missing in, the checked-in tree (or are extra)."""
    present = {p.name for p in OUT_DIR.glob("*.py*")} if OUT_DIR.exists() else set()
    changed = [n for n, text in files.items() if not (OUT_DIR / n).exists() or (OUT_DIR / n).read_text() != text]
    return sorted(set(changed) | (present - set(files)))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="only report drift")
    args = parser.parse_args()
    files = generate()
    stale = drift(files)
    if args.check:
        if stale:
            print(f"generated code drifted from the .proto files: {stale}; run `python protos/generate.py`")
            return 1
        return 0
    OUT_DIR.mkdir(parents=True, exist_ok=True)
    for name in set(p.name for p in OUT_DIR.glob("*.py*")) - set(files):
        (OUT_DIR / name).unlink()
    for name, text in files.items():
        (OUT_DIR / name).write_text(text)
    print(f"wrote {len(files)} files to {OUT_DIR}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
