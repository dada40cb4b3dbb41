"""Image encoders behind one interface: RGB uint8 images → patch tokens [N, L, D] on a square patch grid.

An encoder id names a backend and its source; `encoder_spec(id)` answers the token grid and width without
loading any weights (the controller sizes itself from it, also on the `meta` device), `build_encoder(id)`
loads the module. Backends:

- `dinov2:<dir or hub id>` — DINOv2 through transformers `Dinov2Model`, weights from a local directory or the
  offline Hugging Face cache (`local_files_only`, never a download); patch tokens of the last layer (CLS dropped),
  ImageNet normalisation, images squashed to the model's square input (518 px for the paper). Aliases
  `dinov2-vits14/-vitb14/-vitl14/-vitg14` name Meta's released checkpoints.
- `patch-descriptors-112` — the offline default: fixed, lighting-normalised gradient-orientation and
  chromaticity descriptors on a 7×7 grid of 16-px patches of a 112-px image (chosen by measurement,
  docs/controller.md). No weights, so it runs anywhere and its features can be cached.
- `patch-descriptors-224` — the same descriptors on a 14×14 grid of the same 16-px patches of a 224-px image:
  four times the tokens, for the object's place and size read at twice the resolution.
- `conv-small-112` — a small randomly initialised convolutional patch encoder on the same grid, trained
  end-to-end with the controller (the paper's trainable "ViT-small" ablation, sized for this CPU).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from dexgrasp_client.errors import InvalidArgument, NotFound

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
DINOV2_INPUT = 518  # the paper's input side for both DINOv2 models (37×37 = 1369 patches of 14 px)

DINOV2_ALIASES: dict[str, str] = {
    "dinov2-vits14": "facebook/dinov2-small",
    "dinov2-vitb14": "facebook/dinov2-base",
    "dinov2-vitl14": "facebook/dinov2-large",
    "dinov2-vitg14": "facebook/dinov2-giant",
}
# Widths of the released models, so that a spec (and a parameter count) needs no weights on disk.
_DINOV2_WIDTHS = {"facebook/dinov2-small": 384, "facebook/dinov2-base": 768, "facebook/dinov2-large": 1024,
                  "facebook/dinov2-giant": 1536}
_DINOV2_PATCH = 14

PATCH_DESCRIPTORS = "patch-descriptors-112"
PATCH_DESCRIPTORS_FINE = "patch-descriptors-224"
CONV_SMALL = "conv-small-112"
_CPU_INPUT = 112  # measured: 224 px made the descriptors ~70 ms/image on this CPU, 112 px ~6× less
# 7×7 = 49 patches of 16 px, like the paper's ViT-small ablation (49 patches): the 14×14 grid
# (`PATCH_DESCRIPTORS_FINE`) makes the condition 4× longer, the descriptors 3× and training 4× slower on this CPU
# (docs/controller.md).
_CPU_GRID = 7
_FINE_INPUT, _FINE_GRID = 224, 14
_CELLS = 2  # each patch is split into 2×2 cells, each with its own orientation and colour statistics
_CELL_CHANNELS = 9  # 4 orientation moments, gradient energy, 2 chromaticities, brightness, contrast
_DESCRIPTOR_DIM = _CELLS * _CELLS * _CELL_CHANNELS
_CONV_WIDTH = 128


@dataclass(frozen=True)
class EncoderSpec:
    """What an encoder produces, known without loading it."""

    encoder_id: str
    backend: str  # "dinov2", "patch-descriptors", "conv-small"
    source: str  # weights: a directory or hub id (dinov2), "" when the encoder has none
    input_size: int  # square input side [px]
    grid: int  # patch grid side: L = grid²
    token_dim: int  # D
    trainable: bool  # trained with the controller (True) or frozen, cacheable features (False)
    normalise: str  # "imagenet" or "none": what the pixels fed to the module are

    @property
    def num_tokens(self) -> int:
        return self.grid * self.grid

    @property
    def patch_size(self) -> int:
        return self.input_size // self.grid


def known_encoders() -> list[str]:
    return [PATCH_DESCRIPTORS, PATCH_DESCRIPTORS_FINE, CONV_SMALL, *DINOV2_ALIASES, "dinov2:<directory or hub id>"]


def _dinov2_source(encoder_id: str) -> str:
    if encoder_id in DINOV2_ALIASES:
        return DINOV2_ALIASES[encoder_id]
    return encoder_id.split(":", 1)[1]


def _dinov2_width(source: str) -> int:
    config = Path(source) / "config.json"
    if config.is_file():
        return int(json.loads(config.read_text())["hidden_size"])
    if source in _DINOV2_WIDTHS:
        return _DINOV2_WIDTHS[source]
    from transformers import Dinov2Config

    try:  # the offline cache of a hub id
        return int(Dinov2Config.from_pretrained(source, local_files_only=True).hidden_size)
    except OSError as exc:
        raise NotFound(f"DINOv2 weights {source!r}: not a directory with config.json and not in the offline "
                       f"Hugging Face cache ({exc})") from None


def encoder_spec(encoder_id: str, input_size: int | None = None) -> EncoderSpec:
    """The spec of an encoder id; `input_size` overrides DINOv2's input side (a multiple of 14)."""
    if encoder_id == PATCH_DESCRIPTORS:
        return EncoderSpec(encoder_id, "patch-descriptors", "", _CPU_INPUT, _CPU_GRID, _DESCRIPTOR_DIM, False, "none")
    if encoder_id == PATCH_DESCRIPTORS_FINE:
        return EncoderSpec(encoder_id, "patch-descriptors", "", _FINE_INPUT, _FINE_GRID, _DESCRIPTOR_DIM, False, "none")
    if encoder_id == CONV_SMALL:
        return EncoderSpec(encoder_id, "conv-small", "", _CPU_INPUT, _CPU_GRID, _CONV_WIDTH, True, "imagenet")
    if encoder_id in DINOV2_ALIASES or encoder_id.startswith("dinov2:"):
        size = DINOV2_INPUT if input_size is None else int(input_size)
        if size % _DINOV2_PATCH:
            raise InvalidArgument(f"DINOv2 input size {size} must be a multiple of the patch size {_DINOV2_PATCH}")
        source = _dinov2_source(encoder_id)
        return EncoderSpec(encoder_id, "dinov2", source, size, size // _DINOV2_PATCH, _dinov2_width(source),
                           False, "imagenet")
    raise InvalidArgument(f"unknown encoder {encoder_id!r}; known: {known_encoders()}")


# ------------------------------------------------------------------------------------------- preprocessing
def to_pixels(images: np.ndarray | torch.Tensor, size: int) -> torch.Tensor:
    """RGB uint8 [N, H, W, 3] → float [N, 3, size, size] in 0..1 (squashed, like the paper's resize)."""
    x = torch.as_tensor(images)
    if x.dtype != torch.uint8 or x.ndim != 4 or x.shape[-1] != 3:
        raise InvalidArgument(f"images: expected uint8 [N, H, W, 3] RGB, got {x.dtype} {list(x.shape)}")
    return resize_square(x.permute(0, 3, 1, 2).float().div_(255.0), size)


def resize_square(x: torch.Tensor, size: int) -> torch.Tensor:
    """[N, C, H, W] float → [N, C, size, size]: area averaging when shrinking (alias-free), bilinear when
    enlarging. Training (feature cache) and serving both resize here, so their inputs match exactly."""
    if x.shape[-2:] == (size, size):
        return x
    if x.shape[-2] >= size and x.shape[-1] >= size:
        return F.interpolate(x, size=(size, size), mode="area")
    return F.interpolate(x, size=(size, size), mode="bilinear", align_corners=False).clamp_(0.0, 1.0)


def normalise(pixels: torch.Tensor, how: str) -> torch.Tensor:
    if how == "none":
        return pixels
    mean = pixels.new_tensor(IMAGENET_MEAN).view(1, 3, 1, 1)
    std = pixels.new_tensor(IMAGENET_STD).view(1, 3, 1, 1)
    return (pixels - mean) / std


# ------------------------------------------------------------------------------------------------ encoders
class Encoder(nn.Module):
    """pixels [N, 3, S, S] in 0..1 → tokens [N, L, D]; `encode` takes RGB uint8 frames of any size."""

    def __init__(self, spec: EncoderSpec) -> None:
        super().__init__()
        self.spec = spec

    def tokens(self, pixels: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    def forward(self, pixels: torch.Tensor) -> torch.Tensor:
        return self.tokens(normalise(pixels, self.spec.normalise))

    @torch.inference_mode()
    def encode(self, images: np.ndarray, dtype: torch.dtype = torch.float16) -> torch.Tensor:
        device = next(iter(self.parameters()), torch.empty(0)).device
        return self(to_pixels(images, self.spec.input_size).to(device)).to(dtype)


class PatchDescriptors(Encoder):
    """Per 16-px patch and 2×2 cell: the gradient-magnitude-weighted circular moments of the edge orientation
    (cos/sin of 2φ and 4φ, a compact orientation histogram that ignores the edge's polarity), normalised by
    the patch's gradient energy so that the light's brightness and contrast cancel; the cell's gradient energy
    relative to the image's; its chromaticity (r, g of r+g+b); its brightness relative to the image mean; and
    its local contrast. Everything is elementwise products and average pooling: cheap on a CPU."""

    def __init__(self, spec: EncoderSpec) -> None:
        super().__init__(spec)
        sobel = torch.tensor([[-1.0, 0.0, 1.0], [-2.0, 0.0, 2.0], [-1.0, 0.0, 1.0]]) / 8.0
        self.register_buffer("kernels", torch.stack([sobel, sobel.T])[:, None], persistent=False)

    def tokens(self, pixels: torch.Tensor) -> torch.Tensor:
        n, g, cell = pixels.shape[0], self.spec.grid, self.spec.patch_size // _CELLS
        grey = (0.299 * pixels[:, 0] + 0.587 * pixels[:, 1] + 0.114 * pixels[:, 2])[:, None]
        grad = F.conv2d(F.pad(grey, (1, 1, 1, 1), mode="replicate"), self.kernels)  # [N, 2, S, S]
        gx, gy = grad[:, 0:1], grad[:, 1:2]
        energy = gx * gx + gy * gy  # |g|²; |g|² cos 2φ = gx² - gy², |g|² sin 2φ = 2 gx gy
        c2, s2 = gx * gx - gy * gy, 2 * gx * gy
        magnitude = energy.sqrt()
        inv = 1.0 / magnitude.clamp_min(1e-6)
        # Weighted by |g|: |g| cos 2φ, |g| sin 2φ, |g| cos 4φ, |g| sin 4φ.
        moments = torch.cat([c2 * inv, s2 * inv, (c2 * c2 - s2 * s2) * inv ** 3, 2 * c2 * s2 * inv ** 3], 1)
        pooled = F.avg_pool2d(torch.cat([moments, magnitude], 1), cell)  # [N, 5, 2g, 2g]
        patch_mag = F.avg_pool2d(pooled[:, 4:5], _CELLS)  # per patch
        patch_mag = F.interpolate(patch_mag, scale_factor=_CELLS, mode="nearest")
        orientation = pooled[:, :4] / (patch_mag + 0.02)
        relative_mag = pooled[:, 4:5] / (magnitude.mean(dim=(2, 3), keepdim=True) + 1e-3) - 1.0
        total = pixels.sum(1, keepdim=True).clamp_min(1e-3)
        chroma = F.avg_pool2d(pixels[:, :2] / total, cell) * 3.0 - 1.0  # 0 for grey
        mean = F.avg_pool2d(grey, cell)
        relative = mean / grey.mean(dim=(2, 3), keepdim=True).clamp_min(1e-3) - 1.0
        contrast = (F.avg_pool2d(grey * grey, cell) - mean * mean).clamp_min(0).sqrt() / mean.clamp_min(1e-2)
        cells = torch.cat([orientation, relative_mag.clamp(-1, 3), chroma, relative, contrast], 1)
        cells = cells.view(n, _CELL_CHANNELS, g, _CELLS, g, _CELLS).permute(0, 2, 4, 3, 5, 1)
        return cells.reshape(n, g * g, -1)


class ConvSmall(Encoder):
    """Four stride-2 conv blocks and a 1-px stride-1 mix: 112 px → 7×7 tokens of width 128."""

    def __init__(self, spec: EncoderSpec) -> None:
        super().__init__(spec)
        widths = (3, 32, 64, 96, spec.token_dim)
        layers: list[nn.Module] = []
        for cin, cout in zip(widths[:-1], widths[1:]):
            layers += [nn.Conv2d(cin, cout, 3, stride=2, padding=1), nn.GroupNorm(8, cout), nn.GELU()]
        layers.append(nn.Conv2d(spec.token_dim, spec.token_dim, 1))
        self.net = nn.Sequential(*layers)

    def tokens(self, pixels: torch.Tensor) -> torch.Tensor:
        # Channels-last input halves the conv stack's forward + backward time on CPU (oneDNN's fast path).
        return self.net(pixels.contiguous(memory_format=torch.channels_last)).flatten(2).transpose(1, 2)


class Dinov2(Encoder):
    """Patch tokens of DINOv2's last layer (after its final layer norm), CLS token dropped."""

    def __init__(self, spec: EncoderSpec, model: nn.Module) -> None:
        super().__init__(spec)
        self.model = model.eval().requires_grad_(False)

    def tokens(self, pixels: torch.Tensor) -> torch.Tensor:
        hidden = self.model(pixel_values=pixels).last_hidden_state
        return hidden[:, 1:1 + self.spec.num_tokens]


def load_dinov2(source: str, dtype: torch.dtype = torch.float32) -> nn.Module:
    """`Dinov2Model` from a local directory or the offline cache; never downloads."""
    from transformers import Dinov2Model

    try:
        return Dinov2Model.from_pretrained(source, local_files_only=True, dtype=dtype)
    except OSError as exc:
        raise NotFound(f"DINOv2 weights {source!r} not found locally (a directory saved with save_pretrained, "
                       f"or a hub id already in the offline cache): {exc}") from None


def build_encoder(encoder_id: str, *, input_size: int | None = None, device: str | torch.device = "cpu",
                  dtype: torch.dtype = torch.float32) -> Encoder:
    spec = encoder_spec(encoder_id, input_size)
    if spec.backend == "patch-descriptors":
        encoder: Encoder = PatchDescriptors(spec)
    elif spec.backend == "conv-small":
        encoder = ConvSmall(spec)
    else:
        encoder = Dinov2(spec, load_dinov2(spec.source, dtype))
        if encoder.model.config.patch_size != _DINOV2_PATCH:
            raise InvalidArgument(f"{spec.source}: patch size {encoder.model.config.patch_size}, expected "
                                  f"{_DINOV2_PATCH} (DINOv2 /14 models)")
    if not spec.trainable:
        encoder.requires_grad_(False).eval()
    return encoder.to(device)
