"""The offline tracker: the last mask moved by a constant-velocity prediction, re-cut by GrabCut each frame,
with a colour appearance model that vetoes the hand and finds the object again after it was lost.

Each frame:
1. predict: shift the last mask by the smoothed velocity of its centre;
2. label a window around the prediction for GrabCut: the prediction "probably object", a band around it
   "probably background", the rest "background"; and every pixel whose colour the appearance model gives to
   the background with high odds "background" too — the grey and white arm and hand are learnt as background
   from the ring around the object while they approach, so the mask shrinks to the visible part of the object
   instead of spreading onto the hand;
3. cut (two GrabCut iterations) and keep the region that overlaps the prediction most;
4. when too little is left (the object is hidden, or was moved away), search a window that grows every frame
   for a region of the object's colours near the prediction and, when one is found, re-segment it with GrabCut
   seeded by that region (re-detection after a disturbance or a full occlusion).
Confidence is the mean colour posterior inside the mask times the visible fraction of the first-frame area.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .colour_model import ColourModel, colour_bins
from .grabcut import BACKGROUND, FOREGROUND, PROBABLY_BACKGROUND, PROBABLY_FOREGROUND, cut_labels
from .masks import best_component, clean, disk, mask_box


@dataclass(frozen=True)
class TrackerTuning:
    ring_px: int = 14  # width of the band around the mask the background model learns from
    band_scale: float = 0.35  # how far the object may move or grow in a frame, in object sizes...
    band_min_px: int = 10  # ...and in pixels at least
    iterations: int = 2
    veto_posterior: float = 0.15  # colour this unlikely to be the object is background for GrabCut
    min_visible_fraction: float = 0.02  # of the first-frame area, below which the object counts as hidden
    min_visible_px: int = 12
    search_scale: float = 1.0  # re-detection margin around the prediction, in object sizes...
    search_growth_px: int = 12  # ...plus this per frame unseen
    found_posterior: float = 0.6  # a re-detected region must be at least this likely to be the object
    foreground_rate: float = 0.05
    background_rate: float = 0.25
    confident: float = 0.5  # above this, the frame updates the foreground model and the velocity
    max_growth: float = 2.0  # a mask larger than this times the first-frame area has leaked
    changed_level: int = 40  # a pixel of the prediction whose colour changed by more is an occluder arriving
    moved_fraction: float = 0.4  # ...unless more of the prediction than this changed: then the object moved


class ClassicalTrack:
    """One tracked object; not thread-safe (the session store serialises calls per session)."""

    def __init__(self, image: np.ndarray, mask: np.ndarray, tuning: TrackerTuning = TrackerTuning()) -> None:
        self.tuning = tuning
        self.size = (image.shape[1], image.shape[0])
        self.model = ColourModel(colour_bins(image), mask, self._ring(mask))
        self.reference_area = max(int(np.count_nonzero(mask)), 1)
        box = mask_box(mask)
        self.extent = np.array([box[2] - box[0], box[3] - box[1]]) if box is not None else np.array([20.0, 20.0])
        self.centre = _centroid(mask) if box is not None else np.array(self.size, dtype=np.float64) / 2
        self.mask = mask.copy()
        self.previous = image
        self.velocity = np.zeros(2)
        self.unseen = 0 if box is not None else 1

    def _ring(self, mask: np.ndarray) -> np.ndarray:
        grown = cv2.dilate(mask.astype(np.uint8), disk(self.tuning.ring_px)) > 0
        return grown & ~mask

    def _around(self, centre: np.ndarray, margin: float) -> tuple[int, int, int, int]:
        w, h = self.size
        half = self.extent / 2 + margin
        x1, y1 = int(max(0, centre[0] - half[0])), int(max(0, centre[1] - half[1]))
        x2, y2 = int(min(w, centre[0] + half[0] + 1)), int(min(h, centre[1] + half[1] + 1))
        if x2 - x1 < 4 or y2 - y1 < 4:  # the prediction left the image: search all of it
            return 0, 0, w, h
        return x1, y1, x2, y2

    def close(self) -> None:
        self.previous = None

    def step(self, image: np.ndarray) -> tuple[np.ndarray, float]:
        t = self.tuning
        band = max(t.band_min_px, t.band_scale * float(self.extent.max()))
        found = None
        previous, self.previous = self.previous, image
        if self.unseen == 0:
            predicted = _shift(self.mask, self.velocity)
            found = self._recut(image, predicted, band, previous)
        if found is None:
            found = self._redetect(image, band)
        if found is None:
            self.unseen += 1
            self.velocity *= 0.5
            return np.zeros((self.size[1], self.size[0]), dtype=bool), 0.0
        mask, window, bins, posterior = found
        area = int(np.count_nonzero(mask))
        x1, y1, x2, y2 = window
        inside = mask[y1:y2, x1:x2]
        confidence = float(posterior[inside].mean()) * min(1.0, area / self.reference_area)
        centre = _centroid(mask)
        self.velocity = (0.5 * self.velocity + 0.5 * (centre - self.centre)) if self.unseen == 0 else np.zeros(2)
        self.centre, self.mask, self.unseen = centre, mask, 0
        if area >= 0.5 * self.reference_area:  # a partly hidden object keeps its full extent for the search
            box = mask_box(mask)
            self.extent = np.array([box[2] - box[0], box[3] - box[1]], dtype=np.float64)
        # Only colours already believed to be the object reinforce it, so a leak onto the hand cannot grow.
        believed = inside & (posterior > 0.5) if confidence >= t.confident else None
        self.model.update(bins, believed, self._ring(inside),
                          foreground_rate=t.foreground_rate, background_rate=t.background_rate)
        return mask, confidence

    def _visible(self, area: int) -> bool:
        t = self.tuning
        return max(t.min_visible_px, t.min_visible_fraction * self.reference_area) <= area <= (
            t.max_growth * self.reference_area)

    def _recut(self, image: np.ndarray, predicted: np.ndarray, band: float, previous: np.ndarray | None = None):
        """GrabCut around the predicted mask; None when too little (or far too much) of the object is left.

        With the previous frame, the part of the prediction whose colour changed since (after the predicted
        motion) is an occluder arriving — the hand over a dark object on a dark table has the object's colours,
        but it moves while the object waits — and is background; the unchanged inside is surely the object."""
        box = mask_box(predicted)
        if box is None:
            return None
        w, h = self.size
        margin = band + 2
        x1, y1 = int(max(0, box[0] - margin)), int(max(0, box[1] - margin))
        x2, y2 = int(min(w, box[2] + margin)), int(min(h, box[3] + margin))
        crop, prior = image[y1:y2, x1:x2], predicted[y1:y2, x1:x2]
        bins = colour_bins(crop)
        posterior = self.model.posterior(bins)
        labels = np.full(prior.shape, BACKGROUND, np.uint8)
        labels[cv2.dilate(prior.astype(np.uint8), disk(int(band))) > 0] = PROBABLY_BACKGROUND
        labels[prior] = PROBABLY_FOREGROUND
        if previous is not None:
            before = _shift_image(previous, self.velocity)[y1:y2, x1:x2]
            change = np.abs(crop.astype(np.int16) - before.astype(np.int16)).max(axis=2)
            changed = cv2.morphologyEx((change > self.tuning.changed_level).astype(np.uint8), cv2.MORPH_OPEN,
                                       disk(1)) > 0
            # When most of the object changed, the object itself moved (unpredicted): that is no occluder.
            if np.count_nonzero(prior & changed) <= self.tuning.moved_fraction * np.count_nonzero(prior):
                labels[prior & changed] = BACKGROUND
                steady = cv2.erode((prior & ~changed).astype(np.uint8), disk(2)) > 0
                labels[steady] = FOREGROUND
        labels[posterior < self.tuning.veto_posterior] = BACKGROUND
        cut = cut_labels(crop, labels, self.tuning.iterations)
        cut = clean(cut, prior, open_radius=1) if cut.any() else cut
        if not self._visible(int(np.count_nonzero(cut))):
            return None
        mask = np.zeros((h, w), dtype=bool)
        mask[y1:y2, x1:x2] = cut
        return mask, (x1, y1, x2, y2), bins, posterior

    def _redetect(self, image: np.ndarray, band: float):
        """The object's colours near the prediction, in a window that grows while it is not seen, re-cut."""
        t = self.tuning
        centre = self.centre + self.velocity
        margin = t.search_scale * float(self.extent.max()) + t.search_growth_px * self.unseen
        x1, y1, x2, y2 = self._around(centre, margin)
        posterior = self.model.posterior(colour_bins(image[y1:y2, x1:x2]))
        smooth = cv2.blur(posterior, (5, 5))
        likely = smooth > t.found_posterior
        count, labels, stats, centroids = cv2.connectedComponentsWithStats(likely.astype(np.uint8), connectivity=8)
        if count <= 1:
            return None
        area = stats[1:, cv2.CC_STAT_AREA].astype(np.float64)
        distance = np.linalg.norm(centroids[1:] - (centre - [x1, y1]), axis=1)
        sigma = max(float(self.extent.max()), 16.0) * (1.0 + 0.25 * self.unseen)
        # About the remembered size scores best, so that a large patch of a similar colour does not win.
        score = np.minimum(area, self.reference_area) * np.exp(-0.5 * (distance / sigma) ** 2)
        score[area < max(t.min_visible_px, t.min_visible_fraction * self.reference_area)] = 0
        if score.max() <= 0:
            return None
        seed = np.zeros((self.size[1], self.size[0]), dtype=bool)
        seed[y1:y2, x1:x2] = labels == 1 + int(np.argmax(score))
        return self._recut(image, seed, band)


def _centroid(mask: np.ndarray) -> np.ndarray:
    ys, xs = np.nonzero(mask)
    return np.array([xs.mean(), ys.mean()])


def _shift(mask: np.ndarray, offset: np.ndarray) -> np.ndarray:
    dx, dy = (int(round(v)) for v in offset)
    if dx == 0 and dy == 0:
        return mask
    h, w = mask.shape
    out = np.zeros_like(mask)
    out[max(0, dy):h + min(0, dy), max(0, dx):w + min(0, dx)] = mask[max(0, -dy):h - max(0, dy),
                                                                     max(0, -dx):w - max(0, dx)]
    return out


def _shift_image(image: np.ndarray, offset: np.ndarray) -> np.ndarray:
    dx, dy = (int(round(v)) for v in offset)
    if dx == 0 and dy == 0:
        return image
    return cv2.warpAffine(image, np.float32([[1, 0, dx], [0, 1, dy]]), (image.shape[1], image.shape[0]),
                          borderMode=cv2.BORDER_REPLICATE)


class ClassicalTracker:
    name = "classical"

    def __init__(self, tuning: TrackerTuning = TrackerTuning()) -> None:
        self.tuning = tuning

    def start(self, image: np.ndarray, mask: np.ndarray) -> ClassicalTrack:
        return ClassicalTrack(image, mask, self.tuning)
