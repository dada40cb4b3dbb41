from . import common_pb2 as _common_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class JointInfo(_message.Message):
    __slots__ = ("name", "lower", "upper", "max_speed", "unit", "group")
    NAME_FIELD_NUMBER: _ClassVar[int]
    LOWER_FIELD_NUMBER: _ClassVar[int]
    UPPER_FIELD_NUMBER: _ClassVar[int]
    MAX_SPEED_FIELD_NUMBER: _ClassVar[int]
    UNIT_FIELD_NUMBER: _ClassVar[int]
    GROUP_FIELD_NUMBER: _ClassVar[int]
    name: str
    lower: float
    upper: float
    max_speed: float
    unit: str
    group: str
    def __init__(self, name: _Optional[str] = ..., lower: _Optional[float] = ..., upper: _Optional[float] = ..., max_speed: _Optional[float] = ..., unit: _Optional[str] = ..., group: _Optional[str] = ...) -> None: ...

class CameraInfo(_message.Message):
    __slots__ = ("name", "width", "height", "fovy_deg", "description")
    NAME_FIELD_NUMBER: _ClassVar[int]
    WIDTH_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_FIELD_NUMBER: _ClassVar[int]
    FOVY_DEG_FIELD_NUMBER: _ClassVar[int]
    DESCRIPTION_FIELD_NUMBER: _ClassVar[int]
    name: str
    width: int
    height: int
    fovy_deg: float
    description: str
    def __init__(self, name: _Optional[str] = ..., width: _Optional[int] = ..., height: _Optional[int] = ..., fovy_deg: _Optional[float] = ..., description: _Optional[str] = ...) -> None: ...

class DescribeRobotRequest(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class RobotDescription(_message.Message):
    __slots__ = ("name", "joints", "cameras", "control_hz", "home", "clock", "scene_id", "estopped", "estop_reason", "controller", "holding")
    NAME_FIELD_NUMBER: _ClassVar[int]
    JOINTS_FIELD_NUMBER: _ClassVar[int]
    CAMERAS_FIELD_NUMBER: _ClassVar[int]
    CONTROL_HZ_FIELD_NUMBER: _ClassVar[int]
    HOME_FIELD_NUMBER: _ClassVar[int]
    CLOCK_FIELD_NUMBER: _ClassVar[int]
    SCENE_ID_FIELD_NUMBER: _ClassVar[int]
    ESTOPPED_FIELD_NUMBER: _ClassVar[int]
    ESTOP_REASON_FIELD_NUMBER: _ClassVar[int]
    CONTROLLER_FIELD_NUMBER: _ClassVar[int]
    HOLDING_FIELD_NUMBER: _ClassVar[int]
    name: str
    joints: _containers.RepeatedCompositeFieldContainer[JointInfo]
    cameras: _containers.RepeatedCompositeFieldContainer[CameraInfo]
    control_hz: float
    home: _containers.RepeatedScalarFieldContainer[float]
    clock: str
    scene_id: str
    estopped: bool
    estop_reason: str
    controller: str
    holding: bool
    def __init__(self, name: _Optional[str] = ..., joints: _Optional[_Iterable[_Union[JointInfo, _Mapping]]] = ..., cameras: _Optional[_Iterable[_Union[CameraInfo, _Mapping]]] = ..., control_hz: _Optional[float] = ..., home: _Optional[_Iterable[float]] = ..., clock: _Optional[str] = ..., scene_id: _Optional[str] = ..., estopped: _Optional[bool] = ..., estop_reason: _Optional[str] = ..., controller: _Optional[str] = ..., holding: _Optional[bool] = ...) -> None: ...

class ObserveRequest(_message.Message):
    __slots__ = ("include_images", "encoding", "include_robot_mask")
    INCLUDE_IMAGES_FIELD_NUMBER: _ClassVar[int]
    ENCODING_FIELD_NUMBER: _ClassVar[int]
    INCLUDE_ROBOT_MASK_FIELD_NUMBER: _ClassVar[int]
    include_images: bool
    encoding: _common_pb2.ImageEncoding
    include_robot_mask: bool
    def __init__(self, include_images: _Optional[bool] = ..., encoding: _Optional[_Union[_common_pb2.ImageEncoding, str]] = ..., include_robot_mask: _Optional[bool] = ...) -> None: ...

class StreamObservationsRequest(_message.Message):
    __slots__ = ("rate_hz", "include_images", "encoding", "max_count", "include_robot_mask")
    RATE_HZ_FIELD_NUMBER: _ClassVar[int]
    INCLUDE_IMAGES_FIELD_NUMBER: _ClassVar[int]
    ENCODING_FIELD_NUMBER: _ClassVar[int]
    MAX_COUNT_FIELD_NUMBER: _ClassVar[int]
    INCLUDE_ROBOT_MASK_FIELD_NUMBER: _ClassVar[int]
    rate_hz: float
    include_images: bool
    encoding: _common_pb2.ImageEncoding
    max_count: int
    include_robot_mask: bool
    def __init__(self, rate_hz: _Optional[float] = ..., include_images: _Optional[bool] = ..., encoding: _Optional[_Union[_common_pb2.ImageEncoding, str]] = ..., max_count: _Optional[int] = ..., include_robot_mask: _Optional[bool] = ...) -> None: ...

class ExecuteChunkRequest(_message.Message):
    __slots__ = ("lease_id", "actions", "max_steps", "return_observation")
    LEASE_ID_FIELD_NUMBER: _ClassVar[int]
    ACTIONS_FIELD_NUMBER: _ClassVar[int]
    MAX_STEPS_FIELD_NUMBER: _ClassVar[int]
    RETURN_OBSERVATION_FIELD_NUMBER: _ClassVar[int]
    lease_id: str
    actions: _common_pb2.Tensor
    max_steps: int
    return_observation: bool
    def __init__(self, lease_id: _Optional[str] = ..., actions: _Optional[_Union[_common_pb2.Tensor, _Mapping]] = ..., max_steps: _Optional[int] = ..., return_observation: _Optional[bool] = ...) -> None: ...

class ExecuteChunkReply(_message.Message):
    __slots__ = ("steps_executed", "clamped", "clamp_reasons", "observation", "sim_time")
    STEPS_EXECUTED_FIELD_NUMBER: _ClassVar[int]
    CLAMPED_FIELD_NUMBER: _ClassVar[int]
    CLAMP_REASONS_FIELD_NUMBER: _ClassVar[int]
    OBSERVATION_FIELD_NUMBER: _ClassVar[int]
    SIM_TIME_FIELD_NUMBER: _ClassVar[int]
    steps_executed: int
    clamped: bool
    clamp_reasons: _containers.RepeatedScalarFieldContainer[str]
    observation: _common_pb2.Observation
    sim_time: float
    def __init__(self, steps_executed: _Optional[int] = ..., clamped: _Optional[bool] = ..., clamp_reasons: _Optional[_Iterable[str]] = ..., observation: _Optional[_Union[_common_pb2.Observation, _Mapping]] = ..., sim_time: _Optional[float] = ...) -> None: ...

class AcquireControlRequest(_message.Message):
    __slots__ = ("client_name", "watchdog_s")
    CLIENT_NAME_FIELD_NUMBER: _ClassVar[int]
    WATCHDOG_S_FIELD_NUMBER: _ClassVar[int]
    client_name: str
    watchdog_s: float
    def __init__(self, client_name: _Optional[str] = ..., watchdog_s: _Optional[float] = ...) -> None: ...

class ControlLease(_message.Message):
    __slots__ = ("lease_id", "client_name", "watchdog_s")
    LEASE_ID_FIELD_NUMBER: _ClassVar[int]
    CLIENT_NAME_FIELD_NUMBER: _ClassVar[int]
    WATCHDOG_S_FIELD_NUMBER: _ClassVar[int]
    lease_id: str
    client_name: str
    watchdog_s: float
    def __init__(self, lease_id: _Optional[str] = ..., client_name: _Optional[str] = ..., watchdog_s: _Optional[float] = ...) -> None: ...

class ReleaseControlRequest(_message.Message):
    __slots__ = ("lease_id",)
    LEASE_ID_FIELD_NUMBER: _ClassVar[int]
    lease_id: str
    def __init__(self, lease_id: _Optional[str] = ...) -> None: ...

class ReleaseControlReply(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class ResetRequest(_message.Message):
    __slots__ = ("seed", "clear_estop", "reload_scene", "lease_id")
    SEED_FIELD_NUMBER: _ClassVar[int]
    CLEAR_ESTOP_FIELD_NUMBER: _ClassVar[int]
    RELOAD_SCENE_FIELD_NUMBER: _ClassVar[int]
    LEASE_ID_FIELD_NUMBER: _ClassVar[int]
    seed: int
    clear_estop: bool
    reload_scene: bool
    lease_id: str
    def __init__(self, seed: _Optional[int] = ..., clear_estop: _Optional[bool] = ..., reload_scene: _Optional[bool] = ..., lease_id: _Optional[str] = ...) -> None: ...

class ResetReply(_message.Message):
    __slots__ = ("observation",)
    OBSERVATION_FIELD_NUMBER: _ClassVar[int]
    observation: _common_pb2.Observation
    def __init__(self, observation: _Optional[_Union[_common_pb2.Observation, _Mapping]] = ...) -> None: ...

class PlaceRequest(_message.Message):
    __slots__ = ("lease_id",)
    LEASE_ID_FIELD_NUMBER: _ClassVar[int]
    lease_id: str
    def __init__(self, lease_id: _Optional[str] = ...) -> None: ...

class PlaceReply(_message.Message):
    __slots__ = ("steps_executed", "observation")
    STEPS_EXECUTED_FIELD_NUMBER: _ClassVar[int]
    OBSERVATION_FIELD_NUMBER: _ClassVar[int]
    steps_executed: int
    observation: _common_pb2.Observation
    def __init__(self, steps_executed: _Optional[int] = ..., observation: _Optional[_Union[_common_pb2.Observation, _Mapping]] = ...) -> None: ...

class EStopRequest(_message.Message):
    __slots__ = ("reason",)
    REASON_FIELD_NUMBER: _ClassVar[int]
    reason: str
    def __init__(self, reason: _Optional[str] = ...) -> None: ...

class EStopReply(_message.Message):
    __slots__ = ("latched",)
    LATCHED_FIELD_NUMBER: _ClassVar[int]
    latched: bool
    def __init__(self, latched: _Optional[bool] = ...) -> None: ...

class LoadSceneRequest(_message.Message):
    __slots__ = ("scene_json", "seed", "lease_id")
    SCENE_JSON_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    LEASE_ID_FIELD_NUMBER: _ClassVar[int]
    scene_json: str
    seed: int
    lease_id: str
    def __init__(self, scene_json: _Optional[str] = ..., seed: _Optional[int] = ..., lease_id: _Optional[str] = ...) -> None: ...

class LoadSceneReply(_message.Message):
    __slots__ = ("scene_id", "object_names", "observation")
    SCENE_ID_FIELD_NUMBER: _ClassVar[int]
    OBJECT_NAMES_FIELD_NUMBER: _ClassVar[int]
    OBSERVATION_FIELD_NUMBER: _ClassVar[int]
    scene_id: str
    object_names: _containers.RepeatedScalarFieldContainer[str]
    observation: _common_pb2.Observation
    def __init__(self, scene_id: _Optional[str] = ..., object_names: _Optional[_Iterable[str]] = ..., observation: _Optional[_Union[_common_pb2.Observation, _Mapping]] = ...) -> None: ...

class GroundTruthRequest(_message.Message):
    __slots__ = ("include_masks",)
    INCLUDE_MASKS_FIELD_NUMBER: _ClassVar[int]
    include_masks: bool
    def __init__(self, include_masks: _Optional[bool] = ...) -> None: ...

class ObjectTruth(_message.Message):
    __slots__ = ("name", "category", "position", "height_above_table", "on_table", "in_hand", "left_table", "head_box", "head_mask")
    NAME_FIELD_NUMBER: _ClassVar[int]
    CATEGORY_FIELD_NUMBER: _ClassVar[int]
    POSITION_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_ABOVE_TABLE_FIELD_NUMBER: _ClassVar[int]
    ON_TABLE_FIELD_NUMBER: _ClassVar[int]
    IN_HAND_FIELD_NUMBER: _ClassVar[int]
    LEFT_TABLE_FIELD_NUMBER: _ClassVar[int]
    HEAD_BOX_FIELD_NUMBER: _ClassVar[int]
    HEAD_MASK_FIELD_NUMBER: _ClassVar[int]
    name: str
    category: str
    position: _containers.RepeatedScalarFieldContainer[float]
    height_above_table: float
    on_table: bool
    in_hand: bool
    left_table: bool
    head_box: _common_pb2.Box
    head_mask: _common_pb2.Mask
    def __init__(self, name: _Optional[str] = ..., category: _Optional[str] = ..., position: _Optional[_Iterable[float]] = ..., height_above_table: _Optional[float] = ..., on_table: _Optional[bool] = ..., in_hand: _Optional[bool] = ..., left_table: _Optional[bool] = ..., head_box: _Optional[_Union[_common_pb2.Box, _Mapping]] = ..., head_mask: _Optional[_Union[_common_pb2.Mask, _Mapping]] = ...) -> None: ...

class GroundTruth(_message.Message):
    __slots__ = ("objects", "target", "sim_time")
    OBJECTS_FIELD_NUMBER: _ClassVar[int]
    TARGET_FIELD_NUMBER: _ClassVar[int]
    SIM_TIME_FIELD_NUMBER: _ClassVar[int]
    objects: _containers.RepeatedCompositeFieldContainer[ObjectTruth]
    target: str
    sim_time: float
    def __init__(self, objects: _Optional[_Iterable[_Union[ObjectTruth, _Mapping]]] = ..., target: _Optional[str] = ..., sim_time: _Optional[float] = ...) -> None: ...

class DisturbRequest(_message.Message):
    __slots__ = ("move_object", "drop_from_hand")
    MOVE_OBJECT_FIELD_NUMBER: _ClassVar[int]
    DROP_FROM_HAND_FIELD_NUMBER: _ClassVar[int]
    move_object: MoveObject
    drop_from_hand: DropFromHand
    def __init__(self, move_object: _Optional[_Union[MoveObject, _Mapping]] = ..., drop_from_hand: _Optional[_Union[DropFromHand, _Mapping]] = ...) -> None: ...

class MoveObject(_message.Message):
    __slots__ = ("name", "dx", "dy", "dyaw")
    NAME_FIELD_NUMBER: _ClassVar[int]
    DX_FIELD_NUMBER: _ClassVar[int]
    DY_FIELD_NUMBER: _ClassVar[int]
    DYAW_FIELD_NUMBER: _ClassVar[int]
    name: str
    dx: float
    dy: float
    dyaw: float
    def __init__(self, name: _Optional[str] = ..., dx: _Optional[float] = ..., dy: _Optional[float] = ..., dyaw: _Optional[float] = ...) -> None: ...

class DropFromHand(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class DisturbReply(_message.Message):
    __slots__ = ("ground_truth",)
    GROUND_TRUTH_FIELD_NUMBER: _ClassVar[int]
    ground_truth: GroundTruth
    def __init__(self, ground_truth: _Optional[_Union[GroundTruth, _Mapping]] = ...) -> None: ...
