"""Colour appearance of an object against its surroundings: smoothed RGB histograms and a per-pixel posterior.

The tracker's main cue. The background model is learnt from the ring of pixels around the object, frame after
frame, so whatever comes near the object — the grey and white arm and hand reaching for it, a new table
texture, a coloured light — is learnt as "not the object" before it covers the object, and the mask does not
jump onto the hand.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import uniform_filter

BITS = 4  # 16 levels per channel: coarse enough for 1–3k-pixel objects, fine enough to split similar colours
LEVELS = 1 << BITS
# Probability mass every colour has under the background model on top of what was seen, so that a colour the
# object never showed (fg ≈ 0, bg = 0) reads as "not the object" rather than as 0/0.
_UNSEEN = 0.5 / LEVELS ** 3


def colour_bins(image: np.ndarray) -> np.ndarray:
    """Histogram bin index (int32) of every pixel of an RGB uint8 image."""
    q = (image >> (8 - BITS)).astype(np.int32)
    return (q[..., 0] << (2 * BITS)) | (q[..., 1] << BITS) | q[..., 2]


def histogram(bins: np.ndarray, where: np.ndarray | None = None) -> np.ndarray:
    """Normalised colour histogram (LEVELS³ floats summing to 1) of the selected pixels, blurred across
    neighbouring bins so that a shade the object showed only nearby still counts."""
    values = bins[where] if where is not None else bins.ravel()
    counts = np.bincount(values, minlength=LEVELS ** 3).astype(np.float64)
    if counts.sum() == 0:
        return np.full(LEVELS ** 3, 1.0 / LEVELS ** 3)
    smooth = uniform_filter(counts.reshape(LEVELS, LEVELS, LEVELS), size=3, mode="constant").ravel()
    return smooth / smooth.sum()


class ColourModel:
    """Foreground and background histograms with exponential updates."""

    def __init__(self, bins: np.ndarray, inside: np.ndarray, around: np.ndarray) -> None:
        self.foreground = histogram(bins, inside)
        self.background = histogram(bins, around)

    def posterior(self, bins: np.ndarray) -> np.ndarray:
        """P(object | colour) per pixel, equal priors, float32."""
        table = self.foreground / (self.foreground + self.background + _UNSEEN)
        return table.astype(np.float32)[bins]

    def update(self, bins: np.ndarray, inside: np.ndarray | None, around: np.ndarray, *, foreground_rate: float,
               background_rate: float) -> None:
        if inside is not None and foreground_rate > 0 and inside.any():
            self.foreground = (1 - foreground_rate) * self.foreground + foreground_rate * histogram(bins, inside)
        if background_rate > 0 and around.any():
            self.background = (1 - background_rate) * self.background + background_rate * histogram(bins, around)
