"""Plain-Python messages that several services share, and their one mapping to and from protobuf."""

from __future__ import annotations

import uuid
from dataclasses import dataclass, field

import numpy as np

from . import codec
from .errors import InvalidArgument
from .v1 import common_pb2 as pb


@dataclass
class Observation:
    """What the robot sees at one instant: RGB uint8 frames (None when not asked for) and the joint state."""

    state: np.ndarray  # [13] float64, robot order and units
    capture_time: float  # [s] wall clock (realtime) or sim time (lockstep)
    head: np.ndarray | None = None  # H×W×3 uint8
    wrist: np.ndarray | None = None  # H×W×3 uint8
    head_robot_mask: np.ndarray | None = None  # bool H×W: where the robot itself is seen in head, when asked
    observation_id: str = field(default_factory=lambda: uuid.uuid4().hex[:16])

    def to_proto(self, encoding: int = pb.IMAGE_ENCODING_RGB8) -> pb.Observation:
        msg = pb.Observation(observation_id=self.observation_id, capture_time=codec.to_timestamp(self.capture_time))
        msg.state.positions.extend(np.asarray(self.state, dtype=np.float64).tolist())
        msg.state.capture_time.CopyFrom(msg.capture_time)
        for name in ("head", "wrist"):
            image = getattr(self, name)
            if image is not None:
                getattr(msg, name).CopyFrom(codec.encode_image(image, name, self.capture_time, encoding))
        if self.head_robot_mask is not None:
            msg.head_robot_mask.CopyFrom(codec.encode_mask(self.head_robot_mask, pb.MASK_ENCODING_RLE))
        return msg

    @classmethod
    def from_proto(cls, msg: pb.Observation, *, state_dim: int | None = None, require_images: bool = False,
                   image_sizes: dict[str, tuple[int, int]] | None = None) -> "Observation":
        """Validates as it decodes: state length and finiteness, image layout and (optionally) sizes."""
        state = codec.decode_vector(msg.state.positions, "observation.state.positions", state_dim)
        images = {}
        for name in ("head", "wrist"):
            if msg.HasField(name):
                size = (image_sizes or {}).get(name)
                images[name] = codec.decode_image(getattr(msg, name), f"observation.{name}", expect_size=size)
            elif require_images:
                raise InvalidArgument(f"observation.{name}: missing image")
        robot = None
        if msg.HasField("head_robot_mask"):
            size = (image_sizes or {}).get("head")
            robot = codec.decode_mask(msg.head_robot_mask, "observation.head_robot_mask", expect_size=size)
        return cls(state=state, capture_time=codec.from_timestamp(msg.capture_time), head=images.get("head"),
                   wrist=images.get("wrist"), head_robot_mask=robot,
                   observation_id=msg.observation_id or uuid.uuid4().hex[:16])


@dataclass
class Timing:
    queue_ms: float = 0.0
    preprocess_ms: float = 0.0
    features_ms: float = 0.0
    inference_ms: float = 0.0
    total_ms: float = 0.0

    def to_proto(self) -> pb.Timing:
        return pb.Timing(**self.__dict__)

    @classmethod
    def from_proto(cls, msg: pb.Timing) -> "Timing":
        return cls(msg.queue_ms, msg.preprocess_ms, msg.features_ms, msg.inference_ms, msg.total_ms)


@dataclass
class ActionChunk:
    """Future joint targets: action i is for reference_time + i * step_period_s."""

    actions: np.ndarray  # [horizon, action_dim] float32
    step_period_s: float
    observation_id: str
    reference_time: float
    timing: Timing = field(default_factory=Timing)
    model_id: str = ""

    def to_proto(self) -> pb.ActionChunk:
        return pb.ActionChunk(actions=codec.encode_tensor(np.asarray(self.actions, dtype=np.float32)),
                              step_period_s=self.step_period_s, observation_id=self.observation_id,
                              reference_time=codec.to_timestamp(self.reference_time), timing=self.timing.to_proto(),
                              model_id=self.model_id)

    @classmethod
    def from_proto(cls, msg: pb.ActionChunk) -> "ActionChunk":
        actions = codec.decode_tensor(msg.actions, "chunk.actions", expect_shape=(None, None))
        return cls(actions=actions, step_period_s=msg.step_period_s, observation_id=msg.observation_id,
                   reference_time=codec.from_timestamp(msg.reference_time), timing=Timing.from_proto(msg.timing),
                   model_id=msg.model_id)
