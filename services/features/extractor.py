"""The features service's core: named encoders ("head", "wrist") turning RGB frames into patch tokens."""

from __future__ import annotations

import threading
import time
from typing import Sequence

import numpy as np
import torch

from dexgrasp_client.errors import InvalidArgument, NotFound
from dexgrasp_client.features import EncoderInfo, stack_images
from dexgrasp_client.types import Timing

from .encoders import Encoder, build_encoder, to_pixels

_TORCH_DTYPES = {"float16": torch.float16, "bfloat16": torch.bfloat16}


class FeatureExtractor:
    """`FeaturesAPI` in-process. Thread-safe: one encode at a time per extractor (the model is the bottleneck)."""

    def __init__(self, encoders: dict[str, str], *, input_size: int | None = None, device: str = "cpu",
                 dtype: str = "float16", max_batch: int = 16) -> None:
        if dtype not in _TORCH_DTYPES:
            raise InvalidArgument(f"token dtype {dtype!r}: use one of {sorted(_TORCH_DTYPES)}")
        self.dtype = dtype
        self.max_batch = max_batch
        self._lock = threading.Lock()
        built: dict[str, Encoder] = {}
        self._encoders: dict[str, Encoder] = {}
        for name, encoder_id in encoders.items():
            if encoder_id not in built:
                # A GPU runs DINOv2 in half precision; on a CPU float32 is the fast path.
                weights = _TORCH_DTYPES[dtype] if str(device).startswith("cuda") else torch.float32
                built[encoder_id] = build_encoder(encoder_id, input_size=input_size, device=device, dtype=weights)
            self._encoders[name] = built[encoder_id]
        for name, encoder in self._encoders.items():
            if encoder.spec.trainable:
                raise InvalidArgument(f"encoder {name}={encoder.spec.encoder_id} is trained with the controller; "
                                      "the features service serves frozen encoders only")

    def describe(self) -> list[EncoderInfo]:
        return [EncoderInfo(name, e.spec.backend, e.spec.encoder_id, e.spec.input_size, e.spec.num_tokens,
                            e.spec.token_dim, self.dtype) for name, e in self._encoders.items()]

    def encoder(self, name: str) -> Encoder:
        if name not in self._encoders:
            raise NotFound(f"no encoder {name!r}; available: {sorted(self._encoders)}")
        return self._encoders[name]

    def encode(self, encoder: str, images: np.ndarray | Sequence[np.ndarray]) -> tuple[np.ndarray, Timing]:
        """tokens [N, L, D] float16 (or bfloat16 bit patterns as uint16 when the dtype is bfloat16)."""
        module = self.encoder(encoder)
        frames = stack_images(images)
        if frames.shape[0] > self.max_batch:
            raise InvalidArgument(f"{frames.shape[0]} images in one call; the limit is {self.max_batch}")
        t0 = time.perf_counter()
        with self._lock:
            t1 = time.perf_counter()
            device = next(iter(module.buffers()), next(iter(module.parameters()), torch.empty(0))).device
            pixels = to_pixels(frames, module.spec.input_size).to(device)
            t2 = time.perf_counter()
            with torch.inference_mode():
                tokens = module(pixels).to(_TORCH_DTYPES[self.dtype]).cpu()
            t3 = time.perf_counter()
        out = tokens.view(torch.uint16).numpy() if self.dtype == "bfloat16" else tokens.numpy()
        ms = lambda a, b: 1e3 * (b - a)  # noqa: E731
        return out, Timing(queue_ms=ms(t0, t1), preprocess_ms=ms(t1, t2), features_ms=ms(t2, t3),
                           total_ms=ms(t0, time.perf_counter()))

    def close(self) -> None:
        self._encoders.clear()
