"""The perception contract: its plain-Python results, their protobuf mapping, and the gRPC client.

`PerceptionClient` has the same methods as the service's core (`services.perception.core.Perception`), so an
evaluation loop or the orchestrator cannot tell a local perception from a remote one:

    result = perception.segment(image, box)                  # box: XYXY pixels
    track = perception.start(image, box=box)                 # or mask=...
    for frame in frames:
        mask = perception.step(track.session_id, frame).mask
    perception.stop(track.session_id)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from . import codec
from .channel import Caller, open_channel
from .errors import InvalidArgument
from .v1 import common_pb2 as cpb
from .v1 import perception_pb2 as pb
from .v1 import perception_pb2_grpc

SERVICE = "dexgrasp.v1.PerceptionService"


@dataclass
class SegmentResult:
    mask: np.ndarray  # bool H×W
    score: float  # [0, 1], the backend's own quality estimate
    backend: str
    latency_ms: float = 0.0

    def to_proto(self, encoding: int = cpb.MASK_ENCODING_PNG) -> pb.SegmentReply:
        return pb.SegmentReply(mask=codec.encode_mask(self.mask, encoding), score=self.score, backend=self.backend,
                               latency_ms=self.latency_ms)

    @classmethod
    def from_proto(cls, msg: pb.SegmentReply) -> "SegmentResult":
        return cls(codec.decode_mask(msg.mask, "reply.mask"), msg.score, msg.backend, msg.latency_ms)


@dataclass
class TrackingResult:
    session_id: str
    mask: np.ndarray  # bool H×W; empty while the object is hidden
    confidence: float  # [0, 1]
    frame_index: int  # 0 for the frame the session started on
    latency_ms: float = 0.0

    def to_proto(self, encoding: int = cpb.MASK_ENCODING_PNG) -> pb.TrackingReply:
        return pb.TrackingReply(session_id=self.session_id, mask=codec.encode_mask(self.mask, encoding),
                                confidence=self.confidence, frame_index=self.frame_index,
                                latency_ms=self.latency_ms)

    @classmethod
    def from_proto(cls, msg: pb.TrackingReply) -> "TrackingResult":
        return cls(msg.session_id, codec.decode_mask(msg.mask, "reply.mask"), msg.confidence, msg.frame_index,
                   msg.latency_ms)


class PerceptionAPI(Protocol):
    """What perception offers, locally or over gRPC."""

    def segment(self, image: np.ndarray, box: np.ndarray) -> SegmentResult: ...
    def start(self, image: np.ndarray, *, mask: np.ndarray | None = None,
              box: np.ndarray | None = None) -> TrackingResult: ...
    def step(self, session_id: str, image: np.ndarray, robot_mask: np.ndarray | None = None) -> TrackingResult: ...
    def stop(self, session_id: str) -> None: ...
    def close(self) -> None: ...


def start_request(image: np.ndarray, mask: np.ndarray | None, box: np.ndarray | None,
                  image_encoding: int, mask_encoding: int) -> pb.StartTrackingRequest:
    if (mask is None) == (box is None):
        raise InvalidArgument("start: give exactly one of mask or box")
    request = pb.StartTrackingRequest(image=codec.encode_image(image, encoding=image_encoding),
                                      mask_encoding=mask_encoding)
    if mask is not None:
        request.mask.CopyFrom(codec.encode_mask(mask, cpb.MASK_ENCODING_RLE))
    else:
        request.box.CopyFrom(codec.encode_box(box))
    return request


class PerceptionClient:
    """`PerceptionAPI` over gRPC. Masks come back as RLE by default (smaller and faster than PNG for masks)."""

    def __init__(self, target: str, *, token: str | None = None, timeout_s: float = 30.0,
                 image_encoding: int = cpb.IMAGE_ENCODING_RGB8, mask_encoding: int = cpb.MASK_ENCODING_RLE) -> None:
        self._call = Caller(open_channel(target), "Perception", token=token, timeout_s=timeout_s)
        self._stub = perception_pb2_grpc.PerceptionServiceStub(self._call.channel)
        self._image_encoding = image_encoding
        self._mask_encoding = mask_encoding

    def segment(self, image: np.ndarray, box: np.ndarray) -> SegmentResult:
        request = pb.SegmentRequest(image=codec.encode_image(image, encoding=self._image_encoding),
                                    box=codec.encode_box(box), mask_encoding=self._mask_encoding)
        return SegmentResult.from_proto(self._call(self._stub.Segment, request, idempotent=True))

    def start(self, image: np.ndarray, *, mask: np.ndarray | None = None,
              box: np.ndarray | None = None) -> TrackingResult:
        request = start_request(image, mask, box, self._image_encoding, self._mask_encoding)
        return TrackingResult.from_proto(self._call(self._stub.StartTracking, request))

    def step(self, session_id: str, image: np.ndarray, robot_mask: np.ndarray | None = None) -> TrackingResult:
        request = pb.StepTrackingRequest(session_id=session_id,
                                         image=codec.encode_image(image, encoding=self._image_encoding),
                                         mask_encoding=self._mask_encoding)
        if robot_mask is not None:
            request.robot_mask.CopyFrom(codec.encode_mask(robot_mask, cpb.MASK_ENCODING_RLE))
        return TrackingResult.from_proto(self._call(self._stub.StepTracking, request))

    def stop(self, session_id: str) -> None:
        self._call(self._stub.StopTracking, pb.StopTrackingRequest(session_id=session_id), idempotent=True)

    def close(self) -> None:
        self._call.close()
