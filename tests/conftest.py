import os

# Offscreen rendering without a GPU; set before anything imports mujoco.
os.environ.setdefault("MUJOCO_GL", "egl")

import random
import socket

import pytest

# Ports handed out below the kernel's ephemeral range: a port taken from that range by binding to 0 and released
# can be reused as the source port of any outgoing connection (the services dial each other while the next one
# starts) before its service binds it — `dexgrasp up` then failed with "port in use".
_EPHEMERAL_LOW = 32768
_given: set[int] = set()


def _ephemeral_low() -> int:
    try:
        with open("/proc/sys/net/ipv4/ip_local_port_range") as f:
            return int(f.read().split()[0])
    except (OSError, ValueError, IndexError):
        return _EPHEMERAL_LOW


def _free_port() -> int:
    high = _ephemeral_low()
    for _ in range(1000):
        port = random.randrange(max(1024, high - 12000), high)
        if port in _given:
            continue
        with socket.socket() as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                continue
        _given.add(port)
        return port
    raise RuntimeError(f"no free loopback port below {high}")


@pytest.fixture
def free_port():
    """A function returning a loopback port that is free now (for services started as subprocesses)."""
    return _free_port
