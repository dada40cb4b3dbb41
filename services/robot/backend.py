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

    def observe(self, include_images: bool) -> Observation: ...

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
