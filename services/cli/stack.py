"""`dexgrasp up`: every registered service as a local process on loopback, stopped together.

Children run in their own sessions (so the terminal's Ctrl-C reaches only us and we stop them in order) and
get SIGTERM from the kernel if we die without cleaning up (PR_SET_PDEATHSIG), so no process is left behind.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass

from services.registry import SERVICES

from .health import wait_serving

_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:  # not Linux: the explicit shutdown below still applies
        pass


@dataclass
class Child:
    name: str
    address: str
    http_port: int
    process: subprocess.Popen


def service_addresses(names: list[str]) -> dict[str, tuple[str, int]]:
    """(gRPC host:port, HTTP port) per service from its settings (env / DEXGRASP_CONFIG), as `serve` reads them."""
    out = {}
    for name in names:
        settings = SERVICES[name].settings()
        out[name] = (f"{settings.host}:{settings.grpc_port}", settings.http_port)
    return out


class Stack:
    def __init__(self, names: list[str], env: dict[str, str] | None = None, ready_timeout_s: float = 120.0) -> None:
        self.names = names
        self.env = {**os.environ, **(env or {})}
        self.env.setdefault("MUJOCO_GL", "egl")
        self.ready_timeout_s = ready_timeout_s
        self.children: list[Child] = []

    def start(self) -> None:
        for name, (address, http_port) in service_addresses(self.names).items():
            proc = subprocess.Popen([sys.executable, "-m", "services.cli.main", "serve", name], env=self.env,
                                    start_new_session=True, preexec_fn=_die_with_parent)
            self.children.append(Child(name, address, http_port, proc))
        for child in self.children:
            if not wait_serving(child.address, self.ready_timeout_s, lambda c=child: c.process.poll() is None):
                code = child.process.poll()
                why = f"exited with code {code}" if code is not None else f"not healthy after {self.ready_timeout_s}s"
                raise RuntimeError(f"service {child.name} {why}; see its log above")

    def watch(self, stop: threading.Event) -> int:
        """Waits for `stop` or for a child to die; returns the exit code for `up`."""
        while not stop.wait(0.5):
            for child in self.children:
                code = child.process.poll()
                if code is not None:
                    print(f"service {child.name} exited unexpectedly with code {code}; stopping the stack",
                          file=sys.stderr)
                    return 1
        return 0

    def stop(self, grace_s: float = 10.0) -> None:
        for child in reversed(self.children):
            if child.process.poll() is None:
                child.process.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + grace_s
        for child in self.children:
            try:
                child.process.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                child.process.kill()
                child.process.wait()


def run_up(names: list[str]) -> int:
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    stack = Stack(names)
    try:
        stack.start()
        print("dexgrasp is up:")
        for child in stack.children:
            http = f"  http://127.0.0.1:{child.http_port}" if child.http_port else ""
            print(f"  {child.name:<13} grpc://{child.address}{http}")
        if {"robot", "orchestrator"} <= set(names):
            # The robot starts with its scene's objects on the table: without a picture of the table cleared the
            # planner estimates the table from each image (white objects on a white table go unseen more often).
            print("Set a scene up with the planner's picture of its empty table: dexgrasp sim load --split "
                  "unseen-objects --index 2")
        print("Ctrl-C stops every service.", flush=True)
        return stack.watch(stop)
    except RuntimeError as exc:
        print(f"dexgrasp up failed: {exc}", file=sys.stderr)
        return 1
    finally:
        stack.stop()
        print("all services stopped", flush=True)
