from . import common_pb2 as _common_pb2
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class SegmentRequest(_message.Message):
    __slots__ = ("image", "box", "mask_encoding")
    IMAGE_FIELD_NUMBER: _ClassVar[int]
    BOX_FIELD_NUMBER: _ClassVar[int]
    MASK_ENCODING_FIELD_NUMBER: _ClassVar[int]
    image: _common_pb2.Image
    box: _common_pb2.Box
    mask_encoding: _common_pb2.MaskEncoding
    def __init__(self, image: _Optional[_Union[_common_pb2.Image, _Mapping]] = ..., box: _Optional[_Union[_common_pb2.Box, _Mapping]] = ..., mask_encoding: _Optional[_Union[_common_pb2.MaskEncoding, str]] = ...) -> None: ...

class SegmentReply(_message.Message):
    __slots__ = ("mask", "score", "backend", "latency_ms")
    MASK_FIELD_NUMBER: _ClassVar[int]
    SCORE_FIELD_NUMBER: _ClassVar[int]
    BACKEND_FIELD_NUMBER: _ClassVar[int]
    LATENCY_MS_FIELD_NUMBER: _ClassVar[int]
    mask: _common_pb2.Mask
    score: float
    backend: str
    latency_ms: float
    def __init__(self, mask: _Optional[_Union[_common_pb2.Mask, _Mapping]] = ..., score: _Optional[float] = ..., backend: _Optional[str] = ..., latency_ms: _Optional[float] = ...) -> None: ...

class StartTrackingRequest(_message.Message):
    __slots__ = ("image", "mask", "box", "mask_encoding")
    IMAGE_FIELD_NUMBER: _ClassVar[int]
    MASK_FIELD_NUMBER: _ClassVar[int]
    BOX_FIELD_NUMBER: _ClassVar[int]
    MASK_ENCODING_FIELD_NUMBER: _ClassVar[int]
    image: _common_pb2.Image
    mask: _common_pb2.Mask
    box: _common_pb2.Box
    mask_encoding: _common_pb2.MaskEncoding
    def __init__(self, image: _Optional[_Union[_common_pb2.Image, _Mapping]] = ..., mask: _Optional[_Union[_common_pb2.Mask, _Mapping]] = ..., box: _Optional[_Union[_common_pb2.Box, _Mapping]] = ..., mask_encoding: _Optional[_Union[_common_pb2.MaskEncoding, str]] = ...) -> None: ...

class StepTrackingRequest(_message.Message):
    __slots__ = ("session_id", "image", "mask_encoding", "robot_mask")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    IMAGE_FIELD_NUMBER: _ClassVar[int]
    MASK_ENCODING_FIELD_NUMBER: _ClassVar[int]
    ROBOT_MASK_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    image: _common_pb2.Image
    mask_encoding: _common_pb2.MaskEncoding
    robot_mask: _common_pb2.Mask
    def __init__(self, session_id: _Optional[str] = ..., image: _Optional[_Union[_common_pb2.Image, _Mapping]] = ..., mask_encoding: _Optional[_Union[_common_pb2.MaskEncoding, str]] = ..., robot_mask: _Optional[_Union[_common_pb2.Mask, _Mapping]] = ...) -> None: ...

class TrackingReply(_message.Message):
    __slots__ = ("session_id", "mask", "confidence", "frame_index", "latency_ms")
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    MASK_FIELD_NUMBER: _ClassVar[int]
    CONFIDENCE_FIELD_NUMBER: _ClassVar[int]
    FRAME_INDEX_FIELD_NUMBER: _ClassVar[int]
    LATENCY_MS_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    mask: _common_pb2.Mask
    confidence: float
    frame_index: int
    latency_ms: float
    def __init__(self, session_id: _Optional[str] = ..., mask: _Optional[_Union[_common_pb2.Mask, _Mapping]] = ..., confidence: _Optional[float] = ..., frame_index: _Optional[int] = ..., latency_ms: _Optional[float] = ...) -> None: ...

class StopTrackingRequest(_message.Message):
    __slots__ = ("session_id",)
    SESSION_ID_FIELD_NUMBER: _ClassVar[int]
    session_id: str
    def __init__(self, session_id: _Optional[str] = ...) -> None: ...

class StopTrackingReply(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...
