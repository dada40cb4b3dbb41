"""The planner contract: the paper's four sub-tasks as plain-Python results, their protobuf mapping, the client.

`PlannerClient` has the same methods as the service's core (`services.planner.core.Planner`), so a caller
cannot tell a local planner from a remote one. Images are RGB uint8 H×W×3; boxes are XYXY pixels of the
head image given.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from . import codec
from .channel import Caller, open_channel
from .errors import Unavailable
from .v1 import common_pb2 as cpb
from .v1 import planner_pb2 as pb
from .v1 import planner_pb2_grpc

SERVICE = "dexgrasp.v1.PlannerService"
MAX_PROMPT_CHARS = 2000  # a user prompt or instruction longer than this is refused (the VLM context is finite)


class PlannerAnswerError(Unavailable):
    """The planner's backend is down, too slow, or answered something unusable; `raw_text` is what it said."""

    def __init__(self, message: str, raw_text: str = "") -> None:
        super().__init__(message)
        self.raw_text = raw_text


@dataclass(frozen=True)
class Trace:
    """What every planner answer carries, for the event log."""

    backend: str
    model: str
    latency_ms: float
    raw_text: str
    prompt_version: str

    def to_proto(self) -> pb.PlannerTrace:
        return pb.PlannerTrace(backend=self.backend, model=self.model, latency_ms=self.latency_ms,
                               raw_text=self.raw_text, prompt_version=self.prompt_version)

    @classmethod
    def from_proto(cls, msg: pb.PlannerTrace) -> "Trace":
        return cls(msg.backend, msg.model, msg.latency_ms, msg.raw_text, msg.prompt_version)


@dataclass(frozen=True)
class Proposal:
    instruction: str
    trace: Trace

    def to_proto(self) -> pb.ProposeReply:
        return pb.ProposeReply(instruction=self.instruction, trace=self.trace.to_proto())

    @classmethod
    def from_proto(cls, msg: pb.ProposeReply) -> "Proposal":
        return cls(msg.instruction, Trace.from_proto(msg.trace))


@dataclass(frozen=True)
class Grounding:
    box: np.ndarray  # XYXY float pixels of the head image
    label: str
    description: str
    trace: Trace

    def to_proto(self) -> pb.GroundReply:
        return pb.GroundReply(box=codec.encode_box(self.box), label=self.label, description=self.description,
                              trace=self.trace.to_proto())

    @classmethod
    def from_proto(cls, msg: pb.GroundReply) -> "Grounding":
        return cls(codec.decode_box(msg.box, "ground.box"), msg.label, msg.description, Trace.from_proto(msg.trace))


@dataclass(frozen=True)
class Verification:
    success: bool
    reasoning: str
    trace: Trace

    def to_proto(self) -> pb.VerifyReply:
        return pb.VerifyReply(success=self.success, reasoning=self.reasoning, trace=self.trace.to_proto())

    @classmethod
    def from_proto(cls, msg: pb.VerifyReply) -> "Verification":
        return cls(msg.success, msg.reasoning, Trace.from_proto(msg.trace))


@dataclass(frozen=True)
class Completion:
    done: bool
    reasoning: str
    trace: Trace

    def to_proto(self) -> pb.CheckCompletionReply:
        return pb.CheckCompletionReply(done=self.done, reasoning=self.reasoning, trace=self.trace.to_proto())

    @classmethod
    def from_proto(cls, msg: pb.CheckCompletionReply) -> "Completion":
        return cls(msg.done, msg.reasoning, Trace.from_proto(msg.trace))


@dataclass(frozen=True)
class Background:
    """The planner's picture of the empty table (workcell set-up), as it stands after a change. `used`: the
    backend compares scenes with it (the embedded planner does; a VLM sees each scene alone)."""

    held: bool
    used: bool
    backend: str
    width: int = 0
    height: int = 0

    def to_proto(self) -> pb.Background:
        return pb.Background(held=self.held, used=self.used, backend=self.backend, width=self.width,
                             height=self.height)

    @classmethod
    def from_proto(cls, msg: pb.Background) -> "Background":
        return cls(msg.held, msg.used, msg.backend, msg.width, msg.height)


class PlannerAPI(Protocol):
    """The paper's four planner sub-tasks (§4.1, Appendix A), locally or over gRPC."""

    def propose(self, prompt: str, initial_head: np.ndarray, current_head: np.ndarray) -> Proposal: ...
    def ground(self, instruction: str, head: np.ndarray) -> Grounding: ...
    def verify(self, instruction: str, head: np.ndarray, wrist: np.ndarray) -> Verification: ...
    def check_completion(self, prompt: str, initial_head: np.ndarray, current_head: np.ndarray) -> Completion: ...
    def set_background(self, head: np.ndarray | None) -> Background: ...  # None: forget the picture
    def close(self) -> None: ...


class PlannerClient:
    """`PlannerAPI` over gRPC. Every sub-task is a pure function of its inputs and the set-up picture, and
    setting the same picture twice changes nothing, so all calls are idempotent."""

    def __init__(self, target: str, *, token: str | None = None, timeout_s: float = 120.0,
                 image_encoding: int = cpb.IMAGE_ENCODING_RGB8) -> None:
        self._call = Caller(open_channel(target), "Planner", token=token, timeout_s=timeout_s)
        self._stub = planner_pb2_grpc.PlannerServiceStub(self._call.channel)
        self._encoding = image_encoding

    def _image(self, image: np.ndarray, camera: str) -> cpb.Image:
        return codec.encode_image(image, camera, encoding=self._encoding)

    def propose(self, prompt: str, initial_head: np.ndarray, current_head: np.ndarray) -> Proposal:
        request = pb.ProposeRequest(prompt=prompt, initial_head=self._image(initial_head, "head"),
                                    current_head=self._image(current_head, "head"))
        return Proposal.from_proto(self._call(self._stub.Propose, request, idempotent=True))

    def ground(self, instruction: str, head: np.ndarray) -> Grounding:
        request = pb.GroundRequest(instruction=instruction, head=self._image(head, "head"))
        return Grounding.from_proto(self._call(self._stub.Ground, request, idempotent=True))

    def verify(self, instruction: str, head: np.ndarray, wrist: np.ndarray) -> Verification:
        request = pb.VerifyRequest(instruction=instruction, head=self._image(head, "head"),
                                   wrist=self._image(wrist, "wrist"))
        return Verification.from_proto(self._call(self._stub.Verify, request, idempotent=True))

    def check_completion(self, prompt: str, initial_head: np.ndarray, current_head: np.ndarray) -> Completion:
        request = pb.CheckCompletionRequest(prompt=prompt, initial_head=self._image(initial_head, "head"),
                                            current_head=self._image(current_head, "head"))
        return Completion.from_proto(self._call(self._stub.CheckCompletion, request, idempotent=True))

    def set_background(self, head: np.ndarray | None) -> Background:
        request = (pb.SetBackgroundRequest(clear=True) if head is None
                   else pb.SetBackgroundRequest(head=self._image(head, "head")))
        return Background.from_proto(self._call(self._stub.SetBackground, request, idempotent=True))

    def close(self) -> None:
        self._call.close()
