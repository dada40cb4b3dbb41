"""What a robot backend provides to the driver; the emulator and a hardware adapter implement it.

A backend is not thread-safe: the driver calls it under one lock and owns all pacing and safety.
"""

from __future__ import annotations

from typing import Iterator, Protocol

import numpy as np

from dexgrasp_client.robot import GroundTruth, Move, RobotDescription
from dexgrasp_client.types import Observation


class RobotBackend(Protocol):
    def describe(self) -> RobotDescription: ...

    def state(self) -> np.ndarray:
        """Measured joint values [dof] in robot order and units."""

    def observe(self, include_images: bool, include_robot_mask: bool = False) -> Observation:
        """State, and with `include_images` the camera frames (and, asked, where the robot sees itself in head)."""

    def step(self, target: np.ndarray) -> None:
        """Tracks `target` (already clamped by the driver) for one control period."""

    def time(self) -> float:
        """The backend's clock [s]: simulated time for the emulator."""

    def reset(self, seed: int, reload_scene: bool) -> None:
        """Robot to home; with `reload_scene`, objects back to the scene's poses."""

    def place_motion(self) -> Iterator[np.ndarray]:
        """Joint targets of the scripted post-grasp placing motion, one per control period."""

    def load_scene(self, scene_json: str, seed: int) -> tuple[str, list[str]]:
        """Loads a scene; returns its id and object names."""

    def ground_truth(self, include_masks: bool) -> GroundTruth: ...

    def move_object(self, move: Move) -> None: ...

    def drop_from_hand(self) -> None: ...

    def close(self) -> None: ...


class ThreadBound:
    """Runs every call of a backend on one dedicated thread.

    MuJoCo's offscreen GL contexts (EGL/OSMesa) are current on the thread that made them, and hardware SDKs
    often have the same affinity; gRPC serves calls on a pool of threads. Construct through `create` so the
    backend is also built on its thread.
    """

    def __init__(self, executor, backend) -> None:
        self._executor = executor
        self._backend = backend

    @classmethod
    def create(cls, factory, *args, **kwargs) -> "ThreadBound":
        from concurrent.futures import ThreadPoolExecutor

        executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="robot-backend")
        return cls(executor, executor.submit(factory, *args, **kwargs).result())

    def __getattr__(self, name: str):
        attr = getattr(self._backend, name)
        if not callable(attr):
            return attr

        def call(*args, **kwargs):
            return self._executor.submit(attr, *args, **kwargs).result()

        return call

    def close(self) -> None:
        try:
            self._executor.submit(self._backend.close).result()
        finally:
            self._executor.shutdown(wait=True)
