"""The robot-driver contract: its plain-Python types, their protobuf mapping, and the gRPC client.

`RobotClient` has the same methods as the service's core (`services.robot.driver.RobotDriver`), so a caller
cannot tell a local driver from a remote one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator, Protocol

import numpy as np

from . import codec
from .channel import Caller, open_channel
from .errors import InvalidArgument
from .types import Observation
from .v1 import common_pb2 as cpb
from .v1 import robot_pb2 as pb
from .v1 import robot_pb2_grpc

SERVICE = "dexgrasp.v1.RobotService"


@dataclass(frozen=True)
class Joint:
    name: str
    lower: float
    upper: float
    max_speed: float
    unit: str
    group: str


@dataclass(frozen=True)
class Camera:
    name: str
    width: int
    height: int
    fovy_deg: float
    description: str = ""


@dataclass
class RobotDescription:
    name: str
    joints: list[Joint]
    cameras: list[Camera]
    control_hz: float
    home: list[float]
    clock: str
    scene_id: str = ""
    estopped: bool = False
    estop_reason: str = ""
    controller: str = ""
    holding: bool = False

    @property
    def joint_names(self) -> list[str]:
        return [j.name for j in self.joints]

    def to_proto(self) -> pb.RobotDescription:
        return pb.RobotDescription(
            name=self.name, joints=[pb.JointInfo(**j.__dict__) for j in self.joints],
            cameras=[pb.CameraInfo(**c.__dict__) for c in self.cameras], control_hz=self.control_hz,
            home=self.home, clock=self.clock, scene_id=self.scene_id, estopped=self.estopped,
            estop_reason=self.estop_reason, controller=self.controller, holding=self.holding)

    @classmethod
    def from_proto(cls, msg: pb.RobotDescription) -> "RobotDescription":
        return cls(msg.name,
                   [Joint(j.name, j.lower, j.upper, j.max_speed, j.unit, j.group) for j in msg.joints],
                   [Camera(c.name, c.width, c.height, c.fovy_deg, c.description) for c in msg.cameras],
                   msg.control_hz, list(msg.home), msg.clock, msg.scene_id, msg.estopped, msg.estop_reason,
                   msg.controller, msg.holding)


@dataclass(frozen=True)
class ControlLease:
    lease_id: str
    client_name: str
    watchdog_s: float


@dataclass
class ExecuteResult:
    steps_executed: int
    clamped: bool
    clamp_reasons: list[str]
    sim_time: float
    observation: Observation | None = None

    def to_proto(self) -> pb.ExecuteChunkReply:
        msg = pb.ExecuteChunkReply(steps_executed=self.steps_executed, clamped=self.clamped,
                                   clamp_reasons=self.clamp_reasons, sim_time=self.sim_time)
        if self.observation is not None:
            msg.observation.CopyFrom(self.observation.to_proto())
        return msg

    @classmethod
    def from_proto(cls, msg: pb.ExecuteChunkReply) -> "ExecuteResult":
        obs = Observation.from_proto(msg.observation) if msg.HasField("observation") else None
        return cls(msg.steps_executed, msg.clamped, list(msg.clamp_reasons), msg.sim_time, obs)


@dataclass
class LoadSceneResult:
    scene_id: str
    object_names: list[str]
    observation: Observation


@dataclass
class ObjectTruth:
    name: str
    category: str
    position: np.ndarray
    height_above_table: float
    on_table: bool
    in_hand: bool
    left_table: bool
    head_box: np.ndarray | None = None  # XYXY head-image pixels; None when not visible
    head_mask: np.ndarray | None = None

    def to_proto(self) -> pb.ObjectTruth:
        msg = pb.ObjectTruth(name=self.name, category=self.category, position=list(map(float, self.position)),
                             height_above_table=self.height_above_table, on_table=self.on_table,
                             in_hand=self.in_hand, left_table=self.left_table)
        if self.head_box is not None:
            msg.head_box.CopyFrom(codec.encode_box(self.head_box))
        if self.head_mask is not None:
            msg.head_mask.CopyFrom(codec.encode_mask(self.head_mask, cpb.MASK_ENCODING_RLE))
        return msg

    @classmethod
    def from_proto(cls, msg: pb.ObjectTruth) -> "ObjectTruth":
        box = codec.decode_box(msg.head_box) if msg.HasField("head_box") else None
        mask = codec.decode_mask(msg.head_mask) if msg.HasField("head_mask") else None
        return cls(msg.name, msg.category, np.array(msg.position), msg.height_above_table, msg.on_table,
                   msg.in_hand, msg.left_table, box, mask)


@dataclass
class GroundTruth:
    objects: list[ObjectTruth]
    target: str
    sim_time: float

    def object(self, name: str) -> ObjectTruth:
        for obj in self.objects:
            if obj.name == name:
                return obj
        raise KeyError(f"no object {name!r}; objects: {[o.name for o in self.objects]}")

    def to_proto(self) -> pb.GroundTruth:
        return pb.GroundTruth(objects=[o.to_proto() for o in self.objects], target=self.target,
                              sim_time=self.sim_time)

    @classmethod
    def from_proto(cls, msg: pb.GroundTruth) -> "GroundTruth":
        return cls([ObjectTruth.from_proto(o) for o in msg.objects], msg.target, msg.sim_time)


@dataclass
class Move:
    """Disturbance: shift an object on the table (the paper's human moving the target mid-grasp)."""

    name: str
    dx: float = 0.0
    dy: float = 0.0
    dyaw: float = 0.0


class RobotAPI(Protocol):
    """What a robot driver offers, locally or over gRPC."""

    def describe(self) -> RobotDescription: ...
    def observe(self, include_images: bool = True, include_robot_mask: bool = False) -> Observation: ...
    def stream_observations(self, rate_hz: float = 0.0, include_images: bool = True,
                            max_count: int = 0, include_robot_mask: bool = False) -> Iterator[Observation]: ...
    def acquire_control(self, client_name: str, watchdog_s: float = 0.0) -> ControlLease: ...
    def release_control(self, lease_id: str) -> None: ...
    def execute_chunk(self, lease_id: str, actions: np.ndarray, max_steps: int = 0,
                      return_observation: bool = False) -> ExecuteResult: ...
    def reset(self, seed: int = 0, clear_estop: bool = False, reload_scene: bool = False,
              lease_id: str = "") -> Observation: ...
    def place(self, lease_id: str) -> Observation: ...
    def estop(self, reason: str = "") -> bool: ...
    def load_scene(self, scene_json: str, seed: int = 0, lease_id: str = "") -> LoadSceneResult: ...
    def ground_truth(self, include_masks: bool = False) -> GroundTruth: ...
    def disturb(self, move: Move | None = None, drop_from_hand: bool = False) -> GroundTruth: ...
    def close(self) -> None: ...


class RobotClient:
    """`RobotAPI` over gRPC."""

    def __init__(self, target: str, *, token: str | None = None, timeout_s: float = 60.0,
                 image_encoding: int = cpb.IMAGE_ENCODING_RGB8) -> None:
        self._call = Caller(open_channel(target), "Robot", token=token, timeout_s=timeout_s)
        self._stub = robot_pb2_grpc.RobotServiceStub(self._call.channel)
        self._encoding = image_encoding

    def describe(self) -> RobotDescription:
        return RobotDescription.from_proto(self._call(self._stub.Describe, pb.DescribeRobotRequest(), idempotent=True))

    def observe(self, include_images: bool = True, include_robot_mask: bool = False) -> Observation:
        msg = self._call(self._stub.Observe, pb.ObserveRequest(include_images=include_images,
                                                               include_robot_mask=include_robot_mask,
                                                               encoding=self._encoding), idempotent=True)
        return Observation.from_proto(msg)

    def stream_observations(self, rate_hz: float = 0.0, include_images: bool = True,
                            max_count: int = 0, include_robot_mask: bool = False) -> Iterator[Observation]:
        request = pb.StreamObservationsRequest(rate_hz=rate_hz, include_images=include_images,
                                               include_robot_mask=include_robot_mask,
                                               encoding=self._encoding, max_count=max_count)
        for msg in self._call.stream(self._stub.StreamObservations, request):
            yield Observation.from_proto(msg)

    def acquire_control(self, client_name: str, watchdog_s: float = 0.0) -> ControlLease:
        msg = self._call(self._stub.AcquireControl, pb.AcquireControlRequest(client_name=client_name,
                                                                             watchdog_s=watchdog_s))
        return ControlLease(msg.lease_id, msg.client_name, msg.watchdog_s)

    def release_control(self, lease_id: str) -> None:
        self._call(self._stub.ReleaseControl, pb.ReleaseControlRequest(lease_id=lease_id), idempotent=True)

    def execute_chunk(self, lease_id: str, actions: np.ndarray, max_steps: int = 0,
                      return_observation: bool = False) -> ExecuteResult:
        actions = np.asarray(actions)
        if actions.ndim == 1:
            actions = actions[None]
        if max_steps < 0:  # uint32 on the wire: refuse here with the driver's message rather than protobuf's
            raise InvalidArgument(f"max_steps {max_steps} must be ≥ 0 (0: all)")
        request = pb.ExecuteChunkRequest(lease_id=lease_id, actions=codec.encode_tensor(actions),
                                         max_steps=max_steps, return_observation=return_observation)
        return ExecuteResult.from_proto(self._call(self._stub.ExecuteChunk, request))

    def reset(self, seed: int = 0, clear_estop: bool = False, reload_scene: bool = False,
              lease_id: str = "") -> Observation:
        msg = self._call(self._stub.Reset, pb.ResetRequest(seed=seed, clear_estop=clear_estop,
                                                           reload_scene=reload_scene, lease_id=lease_id))
        return Observation.from_proto(msg.observation)

    def place(self, lease_id: str) -> Observation:
        return Observation.from_proto(self._call(self._stub.Place, pb.PlaceRequest(lease_id=lease_id)).observation)

    def estop(self, reason: str = "") -> bool:
        return self._call(self._stub.EStop, pb.EStopRequest(reason=reason), idempotent=True).latched

    def load_scene(self, scene_json: str, seed: int = 0, lease_id: str = "") -> LoadSceneResult:
        msg = self._call(self._stub.LoadScene, pb.LoadSceneRequest(scene_json=scene_json, seed=seed,
                                                                   lease_id=lease_id))
        return LoadSceneResult(msg.scene_id, list(msg.object_names), Observation.from_proto(msg.observation))

    def ground_truth(self, include_masks: bool = False) -> GroundTruth:
        msg = self._call(self._stub.GetGroundTruth, pb.GroundTruthRequest(include_masks=include_masks),
                         idempotent=True)
        return GroundTruth.from_proto(msg)

    def disturb(self, move: Move | None = None, drop_from_hand: bool = False) -> GroundTruth:
        request = disturb_request(move, drop_from_hand)
        return GroundTruth.from_proto(self._call(self._stub.Disturb, request).ground_truth)

    def close(self) -> None:
        self._call.close()


def disturb_request(move: Move | None, drop_from_hand: bool) -> pb.DisturbRequest:
    if (move is None) == (not drop_from_hand):
        raise InvalidArgument("disturb: give exactly one of move or drop_from_hand")
    if move is not None:
        return pb.DisturbRequest(move_object=pb.MoveObject(name=move.name, dx=move.dx, dy=move.dy, dyaw=move.dyaw))
    return pb.DisturbRequest(drop_from_hand=pb.DropFromHand())
