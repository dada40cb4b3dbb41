"""The offline segmenter: GrabCut seeded by the box, on a crop around it, then one solid region kept.

Measured on the emulator's head views (docs/perception.md): plain RGB beat Lab and contrast stretching under
every background and lighting, and a margin of 0.3 box sizes gives GrabCut enough background to learn from.
The score is how well the mask agrees with a colour model fitted to it: the fraction of pixels in the box
that the model classifies as the mask does (1: colours separate object and background cleanly). It is a weak
quality signal — on 550 emulator objects its correlation with the true IoU was about 0.04, because GrabCut
also cuts well along edges where colours alone do not separate — so callers should not gate on it.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .colour_model import ColourModel, colour_bins
from .grabcut import cut_box
from .masks import clean, clip_box, disk, expand_box


@dataclass(frozen=True)
class SegmenterTuning:
    margin: float = 0.3  # context around the box, in box sizes
    min_margin_px: int = 8
    iterations: int = 4
    box_pad_px: int = 1  # a tight box's edge pixels may belong to the object


class ClassicalSegmenter:
    name = "classical"

    def __init__(self, tuning: SegmenterTuning = SegmenterTuning()) -> None:
        self.tuning = tuning

    def segment(self, image: np.ndarray, box: np.ndarray) -> tuple[np.ndarray, float]:
        t = self.tuning
        h, w = image.shape[:2]
        bx1, by1, bx2, by2 = clip_box(box, (w, h))
        x1, y1, x2, y2 = expand_box(np.array([bx1, by1, bx2, by2]), max(t.min_margin_px,
                                    t.margin * max(bx2 - bx1, by2 - by1)), (w, h))
        crop = image[y1:y2, x1:x2]
        rect = (bx1 - x1 - t.box_pad_px, by1 - y1 - t.box_pad_px, bx2 - x1 + t.box_pad_px, by2 - y1 + t.box_pad_px)
        found = cut_box(crop, rect, t.iterations)
        inside = np.zeros_like(found)
        inside[by1 - y1:by2 - y1, bx1 - x1:bx2 - x1] = True
        found = clean(found & inside)
        mask = np.zeros((h, w), dtype=bool)
        mask[y1:y2, x1:x2] = found
        return mask, _agreement(crop, found, inside)


def _agreement(crop: np.ndarray, found: np.ndarray, inside: np.ndarray) -> float:
    if not found.any():
        return 0.0
    bins = colour_bins(crop)
    around = (cv2.dilate(found.astype(np.uint8), disk(6)) > 0) & ~found
    model = ColourModel(bins, found, around)
    said = model.posterior(bins) > 0.5
    return float(np.mean(said[inside] == found[inside]))
