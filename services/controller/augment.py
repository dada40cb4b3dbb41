"""Image augmentation on float RGB pixels [N, 3, S, S] in 0..1, without torchvision.

`ColorJitter` (the paper's domain randomisation), per image: brightness and contrast scale, saturation blend with
grey, and a hue rotation about the grey axis (a rotation in the YIQ chroma plane, which is linear and so costs one
3×3 matrix per image). `LightJitter`, per episode: one random illumination laid on all its frames.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

_RGB_TO_YIQ = torch.tensor([[0.299, 0.587, 0.114], [0.596, -0.274, -0.322], [0.211, -0.523, 0.312]])
_YIQ_TO_RGB = torch.linalg.inv(_RGB_TO_YIQ)


@dataclass(frozen=True)
class ColorJitter:
    brightness: float = 0.3  # factor in [1 - b, 1 + b]
    contrast: float = 0.4
    saturation: float = 0.5
    hue: float = 0.08  # fraction of a full turn, in [-h, h]

    def __call__(self, pixels: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        n = pixels.shape[0]

        def factor(spread: float) -> torch.Tensor:
            return (1 + (torch.rand(n, generator=generator) * 2 - 1) * spread).view(n, 1, 1, 1).to(pixels)

        x = pixels * factor(self.brightness)
        grey = (0.299 * x[:, 0] + 0.587 * x[:, 1] + 0.114 * x[:, 2])[:, None]
        x = (x - grey.mean(dim=(2, 3), keepdim=True)) * factor(self.contrast) + grey.mean(dim=(2, 3), keepdim=True)
        grey = (0.299 * x[:, 0] + 0.587 * x[:, 1] + 0.114 * x[:, 2])[:, None]
        x = grey + (x - grey) * factor(self.saturation)
        angle = (torch.rand(n, generator=generator) * 2 - 1) * self.hue * 2 * torch.pi
        cos, sin = angle.cos(), angle.sin()
        rot = torch.zeros(n, 3, 3)
        rot[:, 0, 0] = 1
        rot[:, 1, 1], rot[:, 1, 2], rot[:, 2, 1], rot[:, 2, 2] = cos, -sin, sin, cos
        matrix = (_YIQ_TO_RGB @ rot @ _RGB_TO_YIQ).to(x)
        x = torch.einsum("nij,njhw->nihw", matrix, x)
        return x.clamp(0.0, 1.0)


@dataclass(frozen=True)
class LightJitter:
    """A random illumination: an overall gain, a colour cast and a smooth spatial field (light falling from one
    side, a pool of light, a dim corner), multiplied onto the pixels. Drawn once per episode, so an episode keeps
    its light, as a room does; the kinds of change an unseen light makes, not any of the evaluation's presets
    (`sim_robot.lighting`). `share`: the part of the augmented feature-cache variants that get one."""

    share: float = 0.5
    gain: tuple[float, float] = (0.35, 1.15)
    cast: float = 0.25  # per-channel gain in [1 - cast, 1 + cast]
    spread: float = 0.5  # the field's values lie in [1 - spread, 1 + spread] before the gain

    def __post_init__(self) -> None:
        if not 0.0 < self.share <= 1.0:
            raise ValueError(f"light jitter: share must be in (0, 1], got {self.share}")

    def illumination(self, rng: np.random.Generator, size: int) -> torch.Tensor:
        """float [3, size, size] ≥ 0: the multiplier one light makes."""
        gain = rng.uniform(*self.gain) * (1 + rng.uniform(-self.cast, self.cast, 3))
        coarse = 1 + rng.uniform(-self.spread, self.spread, (1, 1, 3, 3))
        field = F.interpolate(torch.as_tensor(coarse, dtype=torch.float32), size=(size, size), mode="bicubic",
                              align_corners=True)[0]
        return (field * torch.as_tensor(gain, dtype=torch.float32).view(3, 1, 1)).clamp_min(0.05)
