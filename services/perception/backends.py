"""What a perception backend provides, and the one place that builds the configured ones.

A segmenter turns a box into a mask; a tracker starts a track from a mask, and the track follows it frame by
frame. Backends receive validated input (RGB uint8 H×W×3, a box inside the image, a bool mask of the image's
size); the core does the validation and the sessions.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from .settings import PerceptionSettings


class Segmenter(Protocol):
    name: str

    def segment(self, image: np.ndarray, box: np.ndarray) -> tuple[np.ndarray, float]:
        """(bool H×W mask, score in [0, 1]) of the object in the XYXY box."""


class Track(Protocol):
    def step(self, image: np.ndarray, robot: np.ndarray | None = None) -> tuple[np.ndarray, float]:
        """(bool H×W mask, confidence in [0, 1]) of the tracked object in the next frame. `robot`, when the
        caller knows it: where the robot's own arm and hand are seen (a model tracker may ignore it)."""

    def close(self) -> None: ...


class Tracker(Protocol):
    name: str

    def start(self, image: np.ndarray, mask: np.ndarray) -> Track: ...


def build_segmenter(settings: PerceptionSettings) -> Segmenter:
    if settings.segmenter == "sam":
        from .sam_segmenter import SamSegmenter

        return SamSegmenter(settings.sam_model_dir, device=settings.device)
    if settings.segmenter == "sam2":
        from .sam2_segmenter import Sam2Segmenter

        return Sam2Segmenter(settings.sam2_model_dir, device=settings.device)
    from .classical_segmenter import ClassicalSegmenter

    return ClassicalSegmenter()


def build_tracker(settings: PerceptionSettings) -> Tracker:
    if settings.tracker == "cutie":
        from .cutie_tracker import CutieTracker

        return CutieTracker(settings.cutie_weights, device=settings.device)
    if settings.tracker == "sam2":
        from .sam2_tracker import Sam2VideoTracker

        return Sam2VideoTracker(settings.sam2_model_dir, device=settings.device)
    from .classical_tracker import ClassicalTracker

    return ClassicalTracker()
