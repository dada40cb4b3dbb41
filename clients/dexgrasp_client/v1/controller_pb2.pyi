from . import common_pb2 as _common_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class DescribeControllerRequest(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class ImageInput(_message.Message):
    __slots__ = ("camera_id", "width", "height", "encodings")
    CAMERA_ID_FIELD_NUMBER: _ClassVar[int]
    WIDTH_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_FIELD_NUMBER: _ClassVar[int]
    ENCODINGS_FIELD_NUMBER: _ClassVar[int]
    camera_id: str
    width: int
    height: int
    encodings: _containers.RepeatedScalarFieldContainer[_common_pb2.ImageEncoding]
    def __init__(self, camera_id: _Optional[str] = ..., width: _Optional[int] = ..., height: _Optional[int] = ..., encodings: _Optional[_Iterable[_Union[_common_pb2.ImageEncoding, str]]] = ...) -> None: ...

class ControllerDescription(_message.Message):
    __slots__ = ("model_id", "horizon", "action_dim", "state_dim", "control_hz", "execute_steps", "inference_steps", "images", "mask_width", "mask_height", "joint_names", "preset", "noise_scale")
    MODEL_ID_FIELD_NUMBER: _ClassVar[int]
    HORIZON_FIELD_NUMBER: _ClassVar[int]
    ACTION_DIM_FIELD_NUMBER: _ClassVar[int]
    STATE_DIM_FIELD_NUMBER: _ClassVar[int]
    CONTROL_HZ_FIELD_NUMBER: _ClassVar[int]
    EXECUTE_STEPS_FIELD_NUMBER: _ClassVar[int]
    INFERENCE_STEPS_FIELD_NUMBER: _ClassVar[int]
    IMAGES_FIELD_NUMBER: _ClassVar[int]
    MASK_WIDTH_FIELD_NUMBER: _ClassVar[int]
    MASK_HEIGHT_FIELD_NUMBER: _ClassVar[int]
    JOINT_NAMES_FIELD_NUMBER: _ClassVar[int]
    PRESET_FIELD_NUMBER: _ClassVar[int]
    NOISE_SCALE_FIELD_NUMBER: _ClassVar[int]
    model_id: str
    horizon: int
    action_dim: int
    state_dim: int
    control_hz: float
    execute_steps: int
    inference_steps: int
    images: _containers.RepeatedCompositeFieldContainer[ImageInput]
    mask_width: int
    mask_height: int
    joint_names: _containers.RepeatedScalarFieldContainer[str]
    preset: str
    noise_scale: float
    def __init__(self, model_id: _Optional[str] = ..., horizon: _Optional[int] = ..., action_dim: _Optional[int] = ..., state_dim: _Optional[int] = ..., control_hz: _Optional[float] = ..., execute_steps: _Optional[int] = ..., inference_steps: _Optional[int] = ..., images: _Optional[_Iterable[_Union[ImageInput, _Mapping]]] = ..., mask_width: _Optional[int] = ..., mask_height: _Optional[int] = ..., joint_names: _Optional[_Iterable[str]] = ..., preset: _Optional[str] = ..., noise_scale: _Optional[float] = ...) -> None: ...

class PredictRequest(_message.Message):
    __slots__ = ("observation", "target_mask", "seed")
    OBSERVATION_FIELD_NUMBER: _ClassVar[int]
    TARGET_MASK_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    observation: _common_pb2.Observation
    target_mask: _common_pb2.Mask
    seed: int
    def __init__(self, observation: _Optional[_Union[_common_pb2.Observation, _Mapping]] = ..., target_mask: _Optional[_Union[_common_pb2.Mask, _Mapping]] = ..., seed: _Optional[int] = ...) -> None: ...
