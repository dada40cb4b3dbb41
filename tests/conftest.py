import os

# Offscreen rendering without a GPU; set before anything imports mujoco.
os.environ.setdefault("MUJOCO_GL", "egl")

import socket

import pytest


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def free_port():
    """A function returning a loopback port that is free now (for services started as subprocesses)."""
    return _free_port
