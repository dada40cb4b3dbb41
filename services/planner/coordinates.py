"""How a VLM writes box coordinates, and the mapping back to pixels of the image the planner was given.

Qwen2.5-VL answers in absolute pixels of its own resized input (sides rounded to multiples of 28 by the
processor's "smart resize"); Qwen2-VL and Qwen3-VL answer on a 0–1000 grid; other models in plain pixels.
The convention is a per-model setting; every box is mapped back, clipped to the image, and refused when
nothing of it is left.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from dexgrasp_client.planner import PlannerAnswerError

# Qwen2.5-VL image processor defaults: patch 14 merged 2×2 → factor 28; pixel budget per image.
QWEN25_FACTOR = 28
QWEN25_MIN_PIXELS = 56 * 56
QWEN25_MAX_PIXELS = 28 * 28 * 16384
GRID_1000 = 1000.0
MIN_BOX_SIDE_PX = 2.0  # a clipped box thinner than this marks no object


def smart_resize(height: int, width: int, factor: int = QWEN25_FACTOR, min_pixels: int = QWEN25_MIN_PIXELS,
                 max_pixels: int = QWEN25_MAX_PIXELS) -> tuple[int, int]:
    """(height, width) that Qwen2.5-VL's processor resizes an image to: multiples of `factor`, aspect kept,
    area within [min_pixels, max_pixels]."""
    h_bar = max(factor, round(height / factor) * factor)
    w_bar = max(factor, round(width / factor) * factor)
    if h_bar * w_bar > max_pixels:
        beta = math.sqrt(height * width / max_pixels)
        h_bar = max(factor, math.floor(height / beta / factor) * factor)
        w_bar = max(factor, math.floor(width / beta / factor) * factor)
    elif h_bar * w_bar < min_pixels:
        beta = math.sqrt(min_pixels / (height * width))
        h_bar = math.ceil(height * beta / factor) * factor
        w_bar = math.ceil(width * beta / factor) * factor
    return h_bar, w_bar


@dataclass(frozen=True)
class Convention:
    name: str
    description: str
    frame: Callable[[int, int], tuple[float, float]]  # (width, height) of the image → (width, height) of the answer frame


def _qwen25(width: int, height: int) -> tuple[float, float]:
    h, w = smart_resize(height, width)
    return float(w), float(h)


CONVENTIONS: dict[str, Convention] = {
    c.name: c
    for c in (
        Convention("qwen2.5-vl", "absolute pixels of the smart-resized input (multiples of 28)", _qwen25),
        Convention("grid-1000", "0-1000 grid over the image (Qwen2-VL, Qwen3-VL)", lambda w, h: (GRID_1000, GRID_1000)),
        Convention("qwen2-vl", "alias of grid-1000", lambda w, h: (GRID_1000, GRID_1000)),
        Convention("qwen3-vl", "alias of grid-1000", lambda w, h: (GRID_1000, GRID_1000)),
        Convention("pixels", "plain pixels of the image as sent", lambda w, h: (float(w), float(h))),
    )
}


def to_image_box(values, convention: str, width: int, height: int, raw_text: str = "") -> np.ndarray:
    """The model's four numbers as an XYXY box in pixels of the width×height image, clipped; a box that is not
    four finite numbers, is inverted, or is empty after clipping raises `PlannerAnswerError`."""
    conv = CONVENTIONS.get(convention)
    if conv is None:
        raise KeyError(f"unknown coordinate convention {convention!r}; valid: {sorted(CONVENTIONS)}")
    try:
        box = np.array([float(v) for v in values], dtype=np.float64)
    except (TypeError, ValueError):
        raise PlannerAnswerError(f"bbox_2d {values!r} is not four numbers", raw_text) from None
    if box.shape != (4,) or not np.isfinite(box).all():
        raise PlannerAnswerError(f"bbox_2d {values!r} is not four finite numbers", raw_text)
    fw, fh = conv.frame(width, height)
    box = box * np.array([width / fw, height / fh, width / fw, height / fh])
    if box[2] < box[0] or box[3] < box[1]:
        raise PlannerAnswerError(f"bbox_2d {values!r} is not top-left to bottom-right", raw_text)
    box = np.clip(box, 0.0, [width, height, width, height])
    if box[2] - box[0] < MIN_BOX_SIDE_PX or box[3] - box[1] < MIN_BOX_SIDE_PX:
        raise PlannerAnswerError(f"bbox_2d {values!r} ({convention}) is empty inside the {width}×{height} image",
                                 raw_text)
    return box
