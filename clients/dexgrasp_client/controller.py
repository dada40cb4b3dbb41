"""The diffusion-controller contract: its plain-Python types, their protobuf mapping, and the gRPC client.

`ControllerClient` has the same methods as the service's core (`services.controller.core.ControllerCore`), so
a robot, the orchestrator or the evaluation cannot tell a local controller from a remote one.

Seeds follow the wire's convention: 0 (or None) asks for fresh noise, any other value makes the chunk
reproducible for the same observation.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Iterator, Protocol

import numpy as np

from . import codec
from .channel import Caller, open_channel
from .errors import InvalidArgument
from .types import ActionChunk, Observation
from .v1 import common_pb2 as cpb
from .v1 import controller_pb2 as pb
from .v1 import controller_pb2_grpc

SERVICE = "dexgrasp.v1.ControllerService"
CAMERAS = ("head", "wrist")  # the controller's image inputs, in the order the model takes them
IMAGE_ENCODINGS = (cpb.IMAGE_ENCODING_RGB8, cpb.IMAGE_ENCODING_PNG, cpb.IMAGE_ENCODING_JPEG)
INT64_MAX = (1 << 63) - 1


@dataclass(frozen=True)
class ImageInput:
    """One camera frame the controller expects: its size and the encodings the server decodes."""

    camera_id: str
    width: int
    height: int
    encodings: tuple[int, ...] = IMAGE_ENCODINGS

    @property
    def size(self) -> tuple[int, int]:
        return self.width, self.height


@dataclass
class ControllerDescription:
    """The handshake: what the served model expects and produces."""

    model_id: str
    preset: str
    horizon: int
    action_dim: int
    state_dim: int
    control_hz: float
    execute_steps: int  # receding horizon: how many of a chunk's actions to execute before the next chunk
    inference_steps: int
    images: list[ImageInput]
    mask_width: int
    mask_height: int
    joint_names: list[str] = field(default_factory=list)
    noise_scale: float = 1.0  # DDIM's starting-noise scale (1: the learnt distribution, < 1: nearer its mode)

    @property
    def step_period_s(self) -> float:
        return 1.0 / self.control_hz

    @property
    def mask_size(self) -> tuple[int, int]:
        return self.mask_width, self.mask_height

    @property
    def image_sizes(self) -> dict[str, tuple[int, int]]:
        """camera id → (width, height)"""
        return {image.camera_id: image.size for image in self.images}

    def to_proto(self) -> pb.ControllerDescription:
        return pb.ControllerDescription(
            model_id=self.model_id, preset=self.preset, horizon=self.horizon, action_dim=self.action_dim,
            state_dim=self.state_dim, control_hz=self.control_hz, execute_steps=self.execute_steps,
            inference_steps=self.inference_steps, mask_width=self.mask_width, mask_height=self.mask_height,
            joint_names=self.joint_names, noise_scale=self.noise_scale,
            images=[pb.ImageInput(camera_id=i.camera_id, width=i.width, height=i.height, encodings=i.encodings)
                    for i in self.images])

    @classmethod
    def from_proto(cls, msg: pb.ControllerDescription) -> "ControllerDescription":
        images = [ImageInput(i.camera_id, i.width, i.height, tuple(i.encodings)) for i in msg.images]
        return cls(msg.model_id, msg.preset, msg.horizon, msg.action_dim, msg.state_dim, msg.control_hz,
                   msg.execute_steps, msg.inference_steps, images, msg.mask_width, msg.mask_height,
                   list(msg.joint_names), msg.noise_scale)


def seed_to_wire(seed: int | None) -> int:
    if seed is None:
        return 0
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or not 0 <= seed <= INT64_MAX:
        raise InvalidArgument(f"seed {seed!r}: expected an integer in 0..2**63-1 (0 or None: fresh noise)")
    return int(seed)


@dataclass
class ControlRequest:
    """One step of a control session: the observation (head + wrist frames, state) and the target mask."""

    observation: Observation
    mask: np.ndarray  # bool H×W in head-image pixels
    seed: int | None = None

    def to_proto(self, image_encoding: int = cpb.IMAGE_ENCODING_RGB8,
                 mask_encoding: int = cpb.MASK_ENCODING_RLE) -> pb.PredictRequest:
        for name in CAMERAS:
            if getattr(self.observation, name) is None:
                raise InvalidArgument(f"observation.{name}: missing image; the controller needs both "
                                      f"{' and '.join(CAMERAS)} frames")
        return pb.PredictRequest(observation=self.observation.to_proto(image_encoding),
                                 target_mask=codec.encode_mask(self.mask, mask_encoding),
                                 seed=seed_to_wire(self.seed))

    @classmethod
    def from_proto(cls, msg: pb.PredictRequest,
                   description: ControllerDescription | None = None) -> "ControlRequest":
        """Decodes and checks the wire format; with a description, also state length and image/mask sizes."""
        sizes = description.image_sizes if description else None
        observation = Observation.from_proto(msg.observation, require_images=True, image_sizes=sizes,
                                             state_dim=description.state_dim if description else None)
        if not msg.HasField("target_mask"):
            raise InvalidArgument("target_mask: missing; send the tracked target mask in head-image pixels")
        mask = codec.decode_mask(msg.target_mask, "target_mask",
                                 expect_size=description.mask_size if description else None)
        return cls(observation, mask, msg.seed or None)


class ControllerAPI(Protocol):
    """What the diffusion controller offers, locally or over gRPC."""

    def describe(self) -> ControllerDescription: ...

    def predict(self, observation: Observation, mask: np.ndarray, seed: int | None = None) -> ActionChunk:
        """One observation (head + wrist RGB uint8 frames, raw state) and the target mask → one action chunk."""

    def control_session(self, requests: Iterable[ControlRequest]) -> Iterator[ActionChunk]:
        """A robot's session: one chunk per request, in order, as each is ready."""

    def close(self) -> None: ...


class ControllerClient:
    """`ControllerAPI` over gRPC.

    Frames travel raw (RGB8) by default: on loopback or a LAN the encode time of PNG/JPEG costs more than the
    bytes it saves; pass `image_encoding=IMAGE_ENCODING_JPEG` over a slow link (lossy, so the model sees
    slightly different pixels). Masks always travel losslessly (RLE).
    """

    def __init__(self, target: str, *, token: str | None = None, timeout_s: float = 30.0,
                 image_encoding: int = cpb.IMAGE_ENCODING_RGB8) -> None:
        self._call = Caller(open_channel(target), "Controller", token=token, timeout_s=timeout_s)
        self._stub = controller_pb2_grpc.ControllerServiceStub(self._call.channel)
        self._encoding = image_encoding

    def describe(self) -> ControllerDescription:
        msg = self._call(self._stub.Describe, pb.DescribeControllerRequest(), idempotent=True)
        return ControllerDescription.from_proto(msg)

    def predict(self, observation: Observation, mask: np.ndarray, seed: int | None = None) -> ActionChunk:
        request = ControlRequest(observation, mask, seed).to_proto(self._encoding)
        # Idempotent: predicting again for the same observation has no side effect, so UNAVAILABLE is retried.
        return ActionChunk.from_proto(self._call(self._stub.Predict, request, idempotent=True))

    def control_session(self, requests: Iterable[ControlRequest]) -> Iterator[ActionChunk]:
        """Streams requests as the caller produces them (e.g. a generator that waits for the next frame)."""
        refused: list[InvalidArgument] = []

        def messages() -> Iterator[pb.PredictRequest]:
            # gRPC consumes this on its own thread and would turn an exception here into a bare CANCELLED;
            # keep the caller's error and end the stream instead, then raise it on the caller's thread.
            for request in requests:
                try:
                    yield request.to_proto(self._encoding)
                except InvalidArgument as exc:
                    refused.append(exc)
                    return

        try:
            for msg in self._call.stream(self._stub.Control, messages()):
                yield ActionChunk.from_proto(msg)
        except Exception:
            if refused:
                raise refused[0] from None
            raise
        if refused:
            raise refused[0]

    def close(self) -> None:
        self._call.close()
