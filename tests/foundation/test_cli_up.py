"""`dexgrasp up` starts every registered service, `status` sees them, Ctrl-C leaves no process behind."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import grpc
import pytest
from grpc_reflection.v1alpha import reflection_pb2, reflection_pb2_grpc

from services.registry import SERVICES

ROOT = Path(__file__).resolve().parents[2]



def _descendants(pid: int) -> set[int]:
    children = set()
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            ppid = int((proc / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        if ppid == pid:
            children.add(int(proc.name))
    for child in list(children):
        children |= _descendants(child)
    return children


def _alive(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.timeout(300)
def test_up_status_and_ctrl_c_leaves_nothing_behind(free_port):
    env = {**os.environ, "MUJOCO_GL": "egl", "PYTHONUNBUFFERED": "1"}
    ports = {}
    for name in SERVICES:  # fresh ports so a developer's running stack does not interfere
        ports[name] = (free_port(), free_port())
        env[f"DEXGRASP_{name.upper()}_GRPC_PORT"] = str(ports[name][0])
        env[f"DEXGRASP_{name.upper()}_HTTP_PORT"] = str(ports[name][1])
    env["DEXGRASP_ROBOT_HEAD_WIDTH"], env["DEXGRASP_ROBOT_HEAD_HEIGHT"] = "160", "120"
    env["DEXGRASP_ROBOT_WRIST_WIDTH"], env["DEXGRASP_ROBOT_WRIST_HEIGHT"] = "160", "120"
    up = subprocess.Popen([sys.executable, "-m", "services.cli.main", "up"], cwd=ROOT, env=env,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline:
            line = up.stdout.readline()
            if not line:
                break
            lines.append(line)
            if "Ctrl-C stops every service" in line:
                break
        output = "".join(lines)
        assert "dexgrasp is up" in output, output
        for name, (grpc_port, _) in ports.items():
            assert f"grpc://127.0.0.1:{grpc_port}" in output
        children = _descendants(up.pid)
        assert len(children) >= len(SERVICES)

        status = subprocess.run([sys.executable, "-m", "services.cli.main", "status"], cwd=ROOT, env=env,
                                capture_output=True, text=True, timeout=60)
        assert status.returncode == 0, status.stdout + status.stderr
        assert status.stdout.count("SERVING") == len(SERVICES)

        # An emulated workcell set up as a real one: the cleared table pictured for the planner, then the objects.
        load = subprocess.run([sys.executable, "-m", "services.cli.main", "sim", "load", "--split", "single-seen",
                               "--index", "1"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=60)
        assert load.returncode == 0, load.stdout + load.stderr
        assert "single-seen-s0-0001" in load.stdout and "the empty table pictured for the planner" in load.stdout

        for name, (grpc_port, _) in ports.items():
            with grpc.insecure_channel(f"127.0.0.1:{grpc_port}") as channel:
                stub = reflection_pb2_grpc.ServerReflectionStub(channel)
                replies = stub.ServerReflectionInfo(iter([reflection_pb2.ServerReflectionRequest(list_services="")]),
                                                    timeout=10)
                names = {s.name for r in replies for s in r.list_services_response.service}
                assert any(n.startswith("dexgrasp.v1.") for n in names), names

        up.send_signal(signal.SIGINT)  # what Ctrl-C in the terminal does
        rest, _ = up.communicate(timeout=60)
        assert up.returncode == 0, "".join(lines) + rest
        assert "all services stopped" in rest
        deadline = time.monotonic() + 5  # `up` has reaped its children; give the kernel a moment to clear them
        while any(_alive(pid) for pid in children) and time.monotonic() < deadline:
            time.sleep(0.05)
        left = [pid for pid in children if _alive(pid)]
        assert not left, f"processes left behind after Ctrl-C: {left}"
        after = subprocess.run([sys.executable, "-m", "services.cli.main", "status"], cwd=ROOT, env=env,
                               capture_output=True, text=True, timeout=60)
        assert after.returncode == 1 and "DOWN" in after.stdout
    finally:
        if up.poll() is None:
            up.kill()
            up.wait()
