"""The orchestrator contract: tasks and their events as plain-Python types, their protobuf and JSON mapping,
and the gRPC client.

`OrchestratorClient` has the same methods as the service's core (`services.orchestrator.core.Orchestrator`):

    task = orchestrator.submit("grasp all bottles")
    for event in orchestrator.events(task.task_id):      # past events first, then live ones until it ends
        print(event.sequence, event.kind, event.message)
    orchestrator.get(task.task_id).status                 # TaskStatus.SUCCEEDED, FAILED or CANCELLED
"""

from __future__ import annotations

import enum
import json
from dataclasses import dataclass, field
from typing import Any, Iterator, Protocol

import numpy as np

from . import codec
from .channel import Caller, open_channel
from .v1 import common_pb2 as cpb
from .v1 import orchestrator_pb2 as pb
from .v1 import orchestrator_pb2_grpc
from .planner import Background

SERVICE = "dexgrasp.v1.OrchestratorService"


class TaskStatus(enum.IntEnum):
    """The proto's `TaskStatus` values; `name.lower()` is the HTTP API's spelling."""

    PENDING = pb.TASK_STATUS_PENDING
    RUNNING = pb.TASK_STATUS_RUNNING
    SUCCEEDED = pb.TASK_STATUS_SUCCEEDED
    FAILED = pb.TASK_STATUS_FAILED
    CANCELLED = pb.TASK_STATUS_CANCELLED

    @property
    def ended(self) -> bool:
        return self in (TaskStatus.SUCCEEDED, TaskStatus.FAILED, TaskStatus.CANCELLED)

    @classmethod
    def parse(cls, text: str) -> "TaskStatus":
        from .errors import InvalidArgument

        try:
            return cls[text.strip().upper()]
        except KeyError:
            raise InvalidArgument(f"status {text!r}: use one of {[s.name.lower() for s in cls]}") from None


@dataclass
class Task:
    task_id: str
    prompt: str
    status: TaskStatus
    created: float  # [s] since the epoch
    updated: float
    grasps_succeeded: int = 0
    attempts: int = 0
    error: str = ""
    max_attempts_per_grasp: int = 0
    max_grasps: int = 0
    idempotency_key: str = ""

    def to_json(self) -> dict[str, Any]:
        return {**self.__dict__, "status": self.status.name.lower()}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> "Task":
        return cls(**{**data, "status": TaskStatus.parse(data["status"])})

    def to_proto(self) -> pb.Task:
        return pb.Task(task_id=self.task_id, prompt=self.prompt, status=int(self.status),
                       created=codec.to_timestamp(self.created), updated=codec.to_timestamp(self.updated),
                       grasps_succeeded=self.grasps_succeeded, attempts=self.attempts, error=self.error,
                       max_attempts_per_grasp=self.max_attempts_per_grasp, max_grasps=self.max_grasps)

    @classmethod
    def from_proto(cls, msg: pb.Task) -> "Task":
        return cls(msg.task_id, msg.prompt, TaskStatus(msg.status), codec.from_timestamp(msg.created),
                   codec.from_timestamp(msg.updated), msg.grasps_succeeded, msg.attempts, msg.error,
                   msg.max_attempts_per_grasp, msg.max_grasps)


@dataclass
class TaskEvent:
    """One step of a task, for the user watching it: what the planner said, where it looked, what happened.

    `kind` is one of EVENT_KINDS; `payload` holds the kind's details (instruction, planner raw text, timings).
    """

    task_id: str
    sequence: int  # 1, 2, ... per task
    time: float  # [s] since the epoch
    kind: str
    message: str
    payload: dict[str, Any] = field(default_factory=dict)
    box: np.ndarray | None = None  # XYXY pixels of the head image the event is about
    mask: np.ndarray | None = None  # bool H×W of that image
    status: TaskStatus | None = None  # on "status" events: the task's new status

    def to_json(self) -> dict[str, Any]:
        """JSON for the HTTP API and the store: the mask as run lengths (`codec.mask_to_rle`)."""
        out: dict[str, Any] = {"task_id": self.task_id, "sequence": self.sequence, "time": self.time,
                               "kind": self.kind, "message": self.message, "payload": self.payload}
        if self.box is not None:
            out["box"] = [float(v) for v in self.box]
        if self.mask is not None:
            h, w = self.mask.shape
            out["mask"] = {"width": w, "height": h, "rle": codec.mask_to_rle(self.mask).tolist()}
        if self.status is not None:
            out["status"] = self.status.name.lower()
        return out

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> "TaskEvent":
        mask = data.get("mask")
        return cls(data["task_id"], data["sequence"], data["time"], data["kind"], data["message"],
                   data.get("payload", {}), np.asarray(data["box"]) if "box" in data else None,
                   codec.rle_to_mask(np.asarray(mask["rle"]), mask["width"], mask["height"]) if mask else None,
                   TaskStatus.parse(data["status"]) if "status" in data else None)

    def to_proto(self) -> pb.TaskEvent:
        msg = pb.TaskEvent(task_id=self.task_id, sequence=self.sequence, time=codec.to_timestamp(self.time),
                           kind=self.kind, message=self.message, payload_json=json.dumps(self.payload))
        if self.box is not None:
            msg.box.CopyFrom(codec.encode_box(self.box))
        if self.mask is not None:
            msg.mask.CopyFrom(codec.encode_mask(self.mask, cpb.MASK_ENCODING_RLE))
        if self.status is not None:
            msg.status = int(self.status)
        return msg

    @classmethod
    def from_proto(cls, msg: pb.TaskEvent) -> "TaskEvent":
        return cls(msg.task_id, msg.sequence, codec.from_timestamp(msg.time), msg.kind, msg.message,
                   json.loads(msg.payload_json or "{}"),
                   codec.decode_box(msg.box, "event.box") if msg.HasField("box") else None,
                   codec.decode_mask(msg.mask, "event.mask") if msg.HasField("mask") else None,
                   TaskStatus(msg.status) if msg.status else None)


# What a task's events say, in the order a grasp produces them (DESIGN.md §2).
EVENT_KINDS = ("status", "completion", "proposal", "grounding", "segmentation", "attempt", "verification",
               "place", "reset", "retry")


class OrchestratorAPI(Protocol):
    """What the orchestrator offers, locally or over gRPC."""

    def submit(self, prompt: str, max_attempts_per_grasp: int = 0, max_grasps: int = 0,
               idempotency_key: str = "") -> Task: ...
    def get(self, task_id: str) -> Task: ...
    def list(self, limit: int = 50, status: TaskStatus | None = None) -> list[Task]: ...
    def cancel(self, task_id: str) -> Task: ...
    def events(self, task_id: str, after_sequence: int = 0) -> Iterator[TaskEvent]: ...
    def capture_background(self) -> Background: ...  # the table cleared, no task running
    def close(self) -> None: ...


class OrchestratorClient:
    """`OrchestratorAPI` over gRPC."""

    def __init__(self, target: str, *, token: str | None = None, timeout_s: float = 30.0) -> None:
        self._call = Caller(open_channel(target), "Orchestrator", token=token, timeout_s=timeout_s)
        self._stub = orchestrator_pb2_grpc.OrchestratorServiceStub(self._call.channel)

    def submit(self, prompt: str, max_attempts_per_grasp: int = 0, max_grasps: int = 0,
               idempotency_key: str = "") -> Task:
        request = pb.SubmitTaskRequest(prompt=prompt, max_attempts_per_grasp=max_attempts_per_grasp,
                                       max_grasps=max_grasps, idempotency_key=idempotency_key)
        # With a key, a resubmission returns the first task, so retrying is safe.
        return Task.from_proto(self._call(self._stub.SubmitTask, request, idempotent=bool(idempotency_key)))

    def get(self, task_id: str) -> Task:
        return Task.from_proto(self._call(self._stub.GetTask, pb.GetTaskRequest(task_id=task_id), idempotent=True))

    def list(self, limit: int = 50, status: TaskStatus | None = None) -> list[Task]:
        request = pb.ListTasksRequest(limit=limit, status=int(status) if status is not None else 0)
        return [Task.from_proto(t) for t in self._call(self._stub.ListTasks, request, idempotent=True).tasks]

    def cancel(self, task_id: str) -> Task:
        return Task.from_proto(self._call(self._stub.CancelTask, pb.CancelTaskRequest(task_id=task_id),
                                          idempotent=True))

    def events(self, task_id: str, after_sequence: int = 0) -> Iterator[TaskEvent]:
        request = pb.StreamEventsRequest(task_id=task_id, after_sequence=after_sequence)
        for msg in self._call.stream(self._stub.StreamEvents, request):
            yield TaskEvent.from_proto(msg)

    def capture_background(self) -> Background:
        # Not retried: the table may have changed since, and a picture with objects on it would be wrong.
        return Background.from_proto(self._call(self._stub.CaptureBackground, pb.CaptureBackgroundRequest()))

    def close(self) -> None:
        self._call.close()
