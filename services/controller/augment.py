"""Image augmentation on float RGB pixels [N, 3, S, S] in 0..1, without torchvision.

`ColorJitter` (the paper's domain randomisation), per image: brightness and contrast scale, saturation blend with
grey, and a hue rotation about the grey axis (a rotation in the YIQ chroma plane, which is linear and so costs one
3×3 matrix per image). `LightJitter`, per episode: one random illumination laid on all its frames.
`MaskPerturbation`, per sample: the errors a tracker makes in the target mask the policy is conditioned on.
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


@dataclass(frozen=True)
class MaskPerturbation:
    """The target mask as a tracker delivers it, not as the emulator knows it: the tracked masks of a grasp
    (`dexgrasp eval perception`) have mean IoU ~0.7–0.9 with the truth, and a policy trained on exact masks
    loses grasps even at 0.91–0.96 (docs/perception.md). On a `share` of the samples, each of: an outline grown
    or shrunk by up to `outline` grid cells, a shift by up to `shift` cells, a part cut away where the fingers
    cover the object (a rectangle of up to `cut` of the mask's box per side), and a spurious piece beside it
    (the arm taken for the object) with probability `spurious`."""

    share: float = 0.5
    outline: int = 2
    shift: int = 3
    cut: float = 0.5
    spurious: float = 0.25

    def __post_init__(self) -> None:
        if not 0.0 < self.share <= 1.0:
            raise ValueError(f"mask perturbation: share must be in (0, 1], got {self.share}")

    def __call__(self, masks: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """masks: float [B, 1, S, S] in 0..1; returns perturbed copies (the rest of the batch unchanged)."""
        out = masks.clone()
        size = masks.shape[-1]

        def uniform(lo: float, hi: float) -> float:
            return lo + (hi - lo) * float(torch.rand((), generator=generator))

        def integer(lo: int, hi: int) -> int:  # inclusive
            return int(torch.randint(lo, hi + 1, (), generator=generator))

        for i in range(masks.shape[0]):
            if uniform(0, 1) >= self.share:
                continue
            m = out[i: i + 1]
            ys, xs = torch.nonzero(m[0, 0] > 0.5, as_tuple=True)
            if len(ys) == 0:  # the object is hidden: the tracker answers an empty mask, as the truth does
                continue
            r = integer(-self.outline, self.outline)
            if r > 0:
                m = F.max_pool2d(m, 2 * r + 1, stride=1, padding=r)
            elif r < 0:
                m = -F.max_pool2d(-m, -2 * r + 1, stride=1, padding=-r)
            dy, dx = integer(-self.shift, self.shift), integer(-self.shift, self.shift)
            m = torch.roll(m, (dy, dx), dims=(2, 3))
            if dy:  # what rolled over the edge is not there
                m[..., (slice(0, dy) if dy > 0 else slice(size + dy, size)), :] = 0
            if dx:
                m[..., (slice(0, dx) if dx > 0 else slice(size + dx, size))] = 0
            y0, y1, x0, x1 = int(ys.min()), int(ys.max()) + 1, int(xs.min()), int(xs.max()) + 1
            h, w = y1 - y0, x1 - x0
            ch, cw = int(h * uniform(0, self.cut)), int(w * uniform(0, self.cut))
            if ch and cw:
                cy, cx = integer(y0, max(y0, y1 - ch)), integer(x0, max(x0, x1 - cw))
                m[..., cy: cy + ch, cx: cx + cw] = 0
            if uniform(0, 1) < self.spurious:
                ph, pw = max(1, int(h * uniform(0.2, 0.6))), max(1, int(w * uniform(0.2, 0.6)))
                py = min(max(0, integer(y0 - ph, y1)), size - ph)
                px = min(max(0, integer(x0 - pw, x1)), size - pw)
                m[..., py: py + ph, px: px + pw] = 1
            out[i: i + 1] = m
        return out
