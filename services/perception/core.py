"""The perception core: box → mask, and tracking sessions, over the configured backends (numpy in, numpy out).

Every input is validated here, before a backend sees it, and refused with `InvalidArgument` saying what was
wrong: an image that is not RGB uint8 H×W×3, a box that is not finite, has no area or lies outside the image
(a box partly outside is clipped to it), a mask of another size than the image or with nothing in it, a frame
of another size than its session's. Unknown or expired sessions are `NotFound`.
"""

from __future__ import annotations

import time

import numpy as np

from dexgrasp_client import codec
from dexgrasp_client.errors import InvalidArgument
from dexgrasp_client.perception import SegmentResult, TrackingResult

from .backends import Segmenter, Tracker
from .sessions import SessionStore


def check_box(box, size: tuple[int, int], what: str = "box") -> np.ndarray:
    """A finite XYXY box with area, clipped to the (width, height) image it must overlap."""
    try:
        values = np.asarray(box, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidArgument(f"{what}: expected 4 numbers (x1, y1, x2, y2), got {box!r}") from None
    if values.shape != (4,):
        raise InvalidArgument(f"{what}: expected 4 numbers (x1, y1, x2, y2), got {values.size}")
    if not np.isfinite(values).all():
        raise InvalidArgument(f"{what}: contains NaN or Inf")
    x1, y1, x2, y2 = values
    if not (x2 > x1 and y2 > y1):
        raise InvalidArgument(f"{what}: ({x1:g}, {y1:g}, {x2:g}, {y2:g}) has zero or negative area; expected "
                              "x1 < x2 and y1 < y2")
    w, h = size
    clipped = np.array([max(x1, 0.0), max(y1, 0.0), min(x2, float(w)), min(y2, float(h))])
    if clipped[2] - clipped[0] < 1 or clipped[3] - clipped[1] < 1:
        raise InvalidArgument(f"{what}: ({x1:g}, {y1:g}, {x2:g}, {y2:g}) lies outside the {w}×{h} image (or covers "
                              "less than a pixel of it)")
    return clipped


def check_mask_for(mask, size: tuple[int, int], what: str = "mask") -> np.ndarray:
    mask = codec.check_mask(mask, what)
    if mask.shape != (size[1], size[0]):
        raise InvalidArgument(f"{what}: {mask.shape[1]}×{mask.shape[0]} does not match the {size[0]}×{size[1]} image")
    if not mask.any():
        raise InvalidArgument(f"{what}: empty; there is nothing to track")
    return mask


def _size(image: np.ndarray) -> tuple[int, int]:
    return image.shape[1], image.shape[0]


class Perception:
    def __init__(self, segmenter: Segmenter, tracker: Tracker, *, max_sessions: int = 64,
                 session_idle_s: float = 60.0) -> None:
        self.segmenter = segmenter
        self.tracker = tracker
        self.sessions = SessionStore(max_sessions, session_idle_s)

    @property
    def backends(self) -> dict[str, str]:
        return {"segmenter": self.segmenter.name, "tracker": self.tracker.name}

    def segment(self, image: np.ndarray, box) -> SegmentResult:
        start = time.perf_counter()
        image = codec.check_rgb(image)
        box = check_box(box, _size(image))
        mask, score = self.segmenter.segment(image, box)
        return SegmentResult(mask, float(score), self.segmenter.name, (time.perf_counter() - start) * 1e3)

    def start(self, image: np.ndarray, *, mask: np.ndarray | None = None, box=None) -> TrackingResult:
        """A new session from the first frame and the object's mask, or its box (segmented first)."""
        start = time.perf_counter()
        image = codec.check_rgb(image)
        if (mask is None) == (box is None):
            raise InvalidArgument("start: give exactly one of mask or box")
        if box is not None:
            mask, _ = self.segmenter.segment(image, check_box(box, _size(image)))
            if not mask.any():
                raise InvalidArgument(f"box {np.round(np.asarray(box, dtype=float), 1).tolist()}: the {self.segmenter.name} segmenter found no "
                                      "object in it; nothing to track")
        else:
            mask = check_mask_for(mask, _size(image))
        session = self.sessions.add(self.tracker.start(image, mask), _size(image))
        return TrackingResult(session.session_id, mask, 1.0, 0, (time.perf_counter() - start) * 1e3)

    def step(self, session_id: str, image: np.ndarray, robot_mask: np.ndarray | None = None) -> TrackingResult:
        """The tracked object in the next frame; `robot_mask`, optional: where the robot's own arm and hand are
        seen in it (the classical tracker never takes those pixels for the object)."""
        start = time.perf_counter()
        image = codec.check_rgb(image)
        if robot_mask is not None:
            robot_mask = check_mask_for(robot_mask, _size(image), "robot_mask")
        with self.sessions.use(session_id) as session:
            if _size(image) != session.size:
                raise InvalidArgument(f"image: {image.shape[1]}×{image.shape[0]} differs from the session's "
                                      f"{session.size[0]}×{session.size[1]} frames")
            mask, confidence = session.track.step(image, robot_mask)
            session.frame_index += 1
            index = session.frame_index
        return TrackingResult(session_id, mask, float(confidence), index, (time.perf_counter() - start) * 1e3)

    def stop(self, session_id: str) -> None:
        self.sessions.remove(session_id)

    def close(self) -> None:
        self.sessions.close()
