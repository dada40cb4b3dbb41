"""The features contract: encoder descriptions, the `FeaturesAPI` protocol, and its gRPC client.

`FeaturesClient` has the same methods as the service's core (`services.features.extractor.FeatureExtractor`),
so the controller computes features in-process or through the service by configuration alone.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, Sequence

import numpy as np

from . import codec
from .channel import Caller, open_channel
from .errors import InvalidArgument
from .types import Timing
from .v1 import common_pb2 as cpb
from .v1 import features_pb2 as pb
from .v1 import features_pb2_grpc

TOKEN_DTYPES = {"float16": cpb.DTYPE_FLOAT16, "bfloat16": cpb.DTYPE_BFLOAT16}


@dataclass(frozen=True)
class EncoderInfo:
    name: str  # "head" / "wrist"
    backend: str
    model_id: str
    input_size: int  # square input side [px]
    num_tokens: int  # L
    token_dim: int  # D
    dtype: str  # "float16" or "bfloat16", as the tokens travel

    def to_proto(self) -> pb.EncoderInfo:
        return pb.EncoderInfo(name=self.name, backend=self.backend, model_id=self.model_id,
                              input_size=self.input_size, num_tokens=self.num_tokens, token_dim=self.token_dim,
                              dtype=TOKEN_DTYPES[self.dtype])

    @classmethod
    def from_proto(cls, msg: pb.EncoderInfo) -> "EncoderInfo":
        names = {v: k for k, v in TOKEN_DTYPES.items()}
        return cls(msg.name, msg.backend, msg.model_id, msg.input_size, msg.num_tokens, msg.token_dim,
                   names.get(msg.dtype, cpb.DType.Name(msg.dtype)))


def bfloat16_to_float32(bits: np.ndarray) -> np.ndarray:
    """uint16 bfloat16 bit patterns → float32 (exact: bfloat16 is the top half of a float32)."""
    return (np.asarray(bits, dtype="<u2").astype("<u4") << 16).view("<f4")


def stack_images(images: np.ndarray | Sequence[np.ndarray], what: str = "images") -> np.ndarray:
    """[N, H, W, 3] uint8 from an array or a list of equally sized RGB frames."""
    if isinstance(images, np.ndarray) and images.ndim == 4:
        arr = images
    else:
        frames = [codec.check_rgb(im, f"{what}[{i}]") for i, im in enumerate(images)]
        if not frames:
            raise InvalidArgument(f"{what}: no images")
        if len({f.shape for f in frames}) != 1:
            raise InvalidArgument(f"{what}: images of one call must share a size, got "
                                  f"{sorted({f.shape[1::-1] for f in frames})}")
        arr = np.stack(frames)
    if arr.dtype != np.uint8 or arr.ndim != 4 or arr.shape[-1] != 3 or arr.shape[0] == 0:
        raise InvalidArgument(f"{what}: expected uint8 [N, H, W, 3] RGB with N ≥ 1, got {arr.dtype} {list(arr.shape)}")
    return arr


class FeaturesAPI(Protocol):
    """Image(s) → patch tokens, locally or over gRPC."""

    def describe(self) -> list[EncoderInfo]: ...
    def encode(self, encoder: str, images: np.ndarray | Sequence[np.ndarray]) -> tuple[np.ndarray, Timing]:
        """tokens [N, L, D] (float16, or float32 holding bfloat16 values) and the server's timing."""
        ...
    def close(self) -> None: ...


class FeaturesClient:
    """`FeaturesAPI` over gRPC; the images of one call travel and are encoded as one batch."""

    def __init__(self, target: str, *, token: str | None = None, timeout_s: float = 30.0,
                 image_encoding: int = cpb.IMAGE_ENCODING_RGB8) -> None:
        self._call = Caller(open_channel(target), "Features", token=token, timeout_s=timeout_s)
        self._stub = features_pb2_grpc.FeaturesServiceStub(self._call.channel)
        self._encoding = image_encoding

    def describe(self) -> list[EncoderInfo]:
        msg = self._call(self._stub.Describe, pb.DescribeFeaturesRequest(), idempotent=True)
        return [EncoderInfo.from_proto(e) for e in msg.encoders]

    def encode(self, encoder: str, images: np.ndarray | Sequence[np.ndarray]) -> tuple[np.ndarray, Timing]:
        frames = stack_images(images)
        request = pb.EncodeRequest(encoder=encoder, images=[codec.encode_image(f, encoder, None, self._encoding)
                                                            for f in frames])
        reply = self._call(self._stub.Encode, request, idempotent=True)
        return decode_tokens(reply.tokens), Timing.from_proto(reply.timing)

    def close(self) -> None:
        self._call.close()


def encode_tokens(tokens: np.ndarray, dtype: str) -> cpb.Tensor:
    """float16 array, or bfloat16 bit patterns (uint16) when dtype is "bfloat16"."""
    if dtype == "bfloat16":
        return codec.encode_bfloat16(tokens)
    return codec.encode_tensor(np.asarray(tokens, dtype=np.float16))


def decode_tokens(msg: cpb.Tensor) -> np.ndarray:
    arr = codec.decode_tensor(msg, "tokens", expect_shape=(None, None, None))
    return bfloat16_to_float32(arr) if msg.dtype == cpb.DTYPE_BFLOAT16 else arr
