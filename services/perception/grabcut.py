"""GrabCut on a crop, seeded by a box or by a labelled mask; shared by the offline segmenter and tracker.

OpenCV's GrabCut fits two colour mixtures (object, background) and cuts along colour edges; it works on BGR
uint8, so RGB is converted at the call. Crops larger than `max_side` are downscaled first: GrabCut's cost
grows with the pixel count, and objects seen by the head camera need no more than ~160 px across.
"""

from __future__ import annotations

import cv2
import numpy as np

MAX_SIDE = 160
BACKGROUND, FOREGROUND, PROBABLY_BACKGROUND, PROBABLY_FOREGROUND = (cv2.GC_BGD, cv2.GC_FGD, cv2.GC_PR_BGD,
                                                                    cv2.GC_PR_FGD)


def _scale(shape: tuple[int, int], max_side: int) -> float:
    return min(1.0, max_side / max(shape))


def cut_box(crop: np.ndarray, rect: tuple[int, int, int, int], iterations: int, max_side: int = MAX_SIDE) -> np.ndarray:
    """Object mask (bool, crop size) inside `rect` (x1, y1, x2, y2 in crop pixels); outside is background."""
    s = _scale(crop.shape[:2], max_side)
    small = cv2.resize(crop, None, fx=s, fy=s, interpolation=cv2.INTER_AREA) if s < 1 else crop
    h, w = small.shape[:2]
    x1, y1 = max(0, int(np.floor(rect[0] * s))), max(0, int(np.floor(rect[1] * s)))
    x2, y2 = min(w, int(np.ceil(rect[2] * s))), min(h, int(np.ceil(rect[3] * s)))
    if x1 == 0 and y1 == 0 and x2 == w and y2 == h:  # GrabCut needs some background to learn from
        x1, y1, x2, y2 = 1, 1, w - 1, h - 1
    if x2 - x1 < 2 or y2 - y1 < 2:
        return np.zeros(crop.shape[:2], dtype=bool)
    labels = np.zeros((h, w), np.uint8)
    bgd, fgd = np.zeros((1, 65)), np.zeros((1, 65))
    cv2.setRNGSeed(0)  # GrabCut seeds its mixtures by k-means on OpenCV's per-thread RNG: same input, same mask
    cv2.grabCut(cv2.cvtColor(small, cv2.COLOR_RGB2BGR), labels, (x1, y1, x2 - x1, y2 - y1), bgd, fgd, iterations,
                cv2.GC_INIT_WITH_RECT)
    return _full_size((labels == FOREGROUND) | (labels == PROBABLY_FOREGROUND), crop.shape[:2])


def cut_labels(crop: np.ndarray, labels: np.ndarray, iterations: int, max_side: int = MAX_SIDE) -> np.ndarray:
    """Object mask (bool, crop size) from initial GrabCut labels (uint8, crop size, the four constants above)."""
    if not ((labels == FOREGROUND) | (labels == PROBABLY_FOREGROUND)).any() or not (
            (labels == BACKGROUND) | (labels == PROBABLY_BACKGROUND)).any():
        return (labels == FOREGROUND) | (labels == PROBABLY_FOREGROUND)
    s = _scale(crop.shape[:2], max_side)
    if s < 1:
        crop = cv2.resize(crop, None, fx=s, fy=s, interpolation=cv2.INTER_AREA)
        small = cv2.resize(labels, (crop.shape[1], crop.shape[0]), interpolation=cv2.INTER_NEAREST)
    else:
        small = labels.copy()
    bgd, fgd = np.zeros((1, 65)), np.zeros((1, 65))
    cv2.setRNGSeed(0)
    try:
        cv2.grabCut(cv2.cvtColor(crop, cv2.COLOR_RGB2BGR), small, None, bgd, fgd, iterations,
                    cv2.GC_INIT_WITH_MASK)
    except cv2.error:  # too few samples of one class to fit its mixture after downscaling
        pass
    return _full_size((small == FOREGROUND) | (small == PROBABLY_FOREGROUND), labels.shape)


def _full_size(mask: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    if mask.shape == tuple(shape):
        return mask
    return cv2.resize(mask.astype(np.uint8), (shape[1], shape[0]), interpolation=cv2.INTER_NEAREST) > 0
