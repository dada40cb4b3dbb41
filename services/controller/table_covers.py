"""Table-cover augmentation: lay a random procedural cover over the table top seen in recorded frames.

The paper's controller is trained on a white table only and meets unseen covers (pads, towels, boards) at test
time; its frozen DINOv2 features carry that. Fixed patch descriptors do not, so the training frames can show
other covers instead: where the recording says the table top is seen (`head_table`/`wrist_table`, collected with
`--table-masks`), the white table's shading — its lit and shadowed brightness, the hand's shadow — is kept and
multiplied onto a cover. Covers are generic families (plain, stripes, checks, smooth blobs, wood-like grain) in
random colours, scales and angles, drawn per episode and camera, so one episode keeps one cover on all its
frames, as a real table does; none is one of the evaluation's six covers (`sim_robot.backgrounds`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

FAMILIES = ("plain", "stripes", "checks", "blobs", "grain")
_TABLE_ALBEDO = 0.93  # sim_robot.backgrounds' white table, lit by the training light: shading = pixel / albedo


def _hsv_to_rgb(h: float, s: float, v: float) -> np.ndarray:
    k = (np.array([5.0, 3.0, 1.0]) + h * 6.0) % 6.0
    return v - v * s * np.clip(np.minimum(k, 4.0 - k), 0.0, 1.0)


def _colour(rng: np.random.Generator) -> np.ndarray:
    """Any hue; saturation and value spread wide, from near-black to pale, as table covers are."""
    return _hsv_to_rgb(rng.uniform(), rng.uniform(0.0, 0.9) ** 1.5, rng.uniform(0.05, 1.0))


def random_cover(rng: np.random.Generator, height: int, width: int) -> torch.Tensor:
    """float RGB [3, height, width] in 0..1: one cover of a random family."""
    family = FAMILIES[rng.integers(len(FAMILIES))]
    ys, xs = torch.meshgrid(torch.arange(height, dtype=torch.float32), torch.arange(width, dtype=torch.float32),
                            indexing="ij")
    angle = rng.uniform(0, math.pi)
    u = (xs * math.cos(angle) + ys * math.sin(angle)) / max(height, width)  # 0..~1.4 across the image
    a, b = (torch.as_tensor(_colour(rng), dtype=torch.float32).view(3, 1, 1) for _ in range(2))
    if family == "plain":
        weight = torch.zeros(height, width)
    elif family == "stripes":
        weight = (torch.sin(2 * math.pi * u * rng.uniform(3, 30)) > rng.uniform(-0.5, 0.5)).float()
    elif family == "checks":
        v = (-xs * math.sin(angle) + ys * math.cos(angle)) / max(height, width)
        cells = rng.uniform(3, 25)
        weight = ((torch.floor(u * cells) + torch.floor(v * cells)) % 2).float()
    elif family == "blobs":
        coarse = torch.as_tensor(rng.uniform(0, 1, (1, 1, rng.integers(3, 12), rng.integers(3, 12))),
                                 dtype=torch.float32)
        weight = F.interpolate(coarse, size=(height, width), mode="bicubic", align_corners=False)[0, 0]
        weight = weight.clamp(0, 1)
    else:  # grain: warped sinusoidal rings of two wood tones
        v = (-xs * math.sin(angle) + ys * math.cos(angle)) / max(height, width)
        t = u * rng.uniform(8, 40) + rng.uniform(0.3, 1.5) * torch.sin(v * rng.uniform(3, 12))
        weight = (0.5 + 0.5 * torch.sin(2 * math.pi * t)) ** 2
    cover = a * (1 - weight) + b * weight
    noise = torch.as_tensor(rng.normal(0, rng.uniform(0, 0.04), (1, height, width)), dtype=torch.float32)
    return (cover + noise).clamp(0, 1)


@dataclass(frozen=True)
class TableCovers:
    """Lays covers on the table top of frames. `share`: the part of the augmented feature-cache variants that
    get a cover (the others keep the white table); `whole`: the part of covers laid over all the table seen (the
    rest cover a random rectangle of it, like a pad on a table)."""

    share: float = 0.5
    whole: float = 0.5

    def __post_init__(self) -> None:
        if not (0.0 < self.share <= 1.0 and 0.0 <= self.whole <= 1.0):
            raise ValueError(f"table covers: share must be in (0, 1] and whole in [0, 1], got {self}")

    def __call__(self, frames: np.ndarray, table: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """RGB uint8 [T, H, W, 3] and the table masks bool [T, H, W] → the frames with one cover laid on all."""
        t, h, w = table.shape
        if frames.shape[:3] != (t, h, w):
            raise ValueError(f"table masks {table.shape} do not match the frames {frames.shape}")
        cover = random_cover(rng, h, w).permute(1, 2, 0)  # [H, W, 3]
        region = torch.ones(h, w, dtype=torch.bool)
        if rng.uniform() >= self.whole:  # a pad: at least half the view each way, anywhere in it
            rh, rw = int(h * rng.uniform(0.5, 1.0)), int(w * rng.uniform(0.5, 1.0))
            y0, x0 = rng.integers(0, h - rh + 1), rng.integers(0, w - rw + 1)
            region = torch.zeros(h, w, dtype=torch.bool)
            region[y0:y0 + rh, x0:x0 + rw] = True
        x = torch.from_numpy(np.ascontiguousarray(frames)).float().div_(255.0)
        shading = (x / _TABLE_ALBEDO).clamp(0, 1.2)
        where = (torch.from_numpy(np.ascontiguousarray(table)) & region)[..., None]
        out = torch.where(where, (cover * shading).clamp(0, 1), x)
        return (out * 255).round().to(torch.uint8).numpy()
