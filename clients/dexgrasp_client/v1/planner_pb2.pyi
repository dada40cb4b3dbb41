from . import common_pb2 as _common_pb2
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class PlannerTrace(_message.Message):
    __slots__ = ("backend", "model", "latency_ms", "raw_text", "prompt_version")
    BACKEND_FIELD_NUMBER: _ClassVar[int]
    MODEL_FIELD_NUMBER: _ClassVar[int]
    LATENCY_MS_FIELD_NUMBER: _ClassVar[int]
    RAW_TEXT_FIELD_NUMBER: _ClassVar[int]
    PROMPT_VERSION_FIELD_NUMBER: _ClassVar[int]
    backend: str
    model: str
    latency_ms: float
    raw_text: str
    prompt_version: str
    def __init__(self, backend: _Optional[str] = ..., model: _Optional[str] = ..., latency_ms: _Optional[float] = ..., raw_text: _Optional[str] = ..., prompt_version: _Optional[str] = ...) -> None: ...

class ProposeRequest(_message.Message):
    __slots__ = ("prompt", "initial_head", "current_head")
    PROMPT_FIELD_NUMBER: _ClassVar[int]
    INITIAL_HEAD_FIELD_NUMBER: _ClassVar[int]
    CURRENT_HEAD_FIELD_NUMBER: _ClassVar[int]
    prompt: str
    initial_head: _common_pb2.Image
    current_head: _common_pb2.Image
    def __init__(self, prompt: _Optional[str] = ..., initial_head: _Optional[_Union[_common_pb2.Image, _Mapping]] = ..., current_head: _Optional[_Union[_common_pb2.Image, _Mapping]] = ...) -> None: ...

class ProposeReply(_message.Message):
    __slots__ = ("instruction", "trace")
    INSTRUCTION_FIELD_NUMBER: _ClassVar[int]
    TRACE_FIELD_NUMBER: _ClassVar[int]
    instruction: str
    trace: PlannerTrace
    def __init__(self, instruction: _Optional[str] = ..., trace: _Optional[_Union[PlannerTrace, _Mapping]] = ...) -> None: ...

class GroundRequest(_message.Message):
    __slots__ = ("instruction", "head")
    INSTRUCTION_FIELD_NUMBER: _ClassVar[int]
    HEAD_FIELD_NUMBER: _ClassVar[int]
    instruction: str
    head: _common_pb2.Image
    def __init__(self, instruction: _Optional[str] = ..., head: _Optional[_Union[_common_pb2.Image, _Mapping]] = ...) -> None: ...

class GroundReply(_message.Message):
    __slots__ = ("box", "label", "description", "trace")
    BOX_FIELD_NUMBER: _ClassVar[int]
    LABEL_FIELD_NUMBER: _ClassVar[int]
    DESCRIPTION_FIELD_NUMBER: _ClassVar[int]
    TRACE_FIELD_NUMBER: _ClassVar[int]
    box: _common_pb2.Box
    label: str
    description: str
    trace: PlannerTrace
    def __init__(self, box: _Optional[_Union[_common_pb2.Box, _Mapping]] = ..., label: _Optional[str] = ..., description: _Optional[str] = ..., trace: _Optional[_Union[PlannerTrace, _Mapping]] = ...) -> None: ...

class VerifyRequest(_message.Message):
    __slots__ = ("instruction", "head", "wrist")
    INSTRUCTION_FIELD_NUMBER: _ClassVar[int]
    HEAD_FIELD_NUMBER: _ClassVar[int]
    WRIST_FIELD_NUMBER: _ClassVar[int]
    instruction: str
    head: _common_pb2.Image
    wrist: _common_pb2.Image
    def __init__(self, instruction: _Optional[str] = ..., head: _Optional[_Union[_common_pb2.Image, _Mapping]] = ..., wrist: _Optional[_Union[_common_pb2.Image, _Mapping]] = ...) -> None: ...

class VerifyReply(_message.Message):
    __slots__ = ("success", "reasoning", "trace")
    SUCCESS_FIELD_NUMBER: _ClassVar[int]
    REASONING_FIELD_NUMBER: _ClassVar[int]
    TRACE_FIELD_NUMBER: _ClassVar[int]
    success: bool
    reasoning: str
    trace: PlannerTrace
    def __init__(self, success: _Optional[bool] = ..., reasoning: _Optional[str] = ..., trace: _Optional[_Union[PlannerTrace, _Mapping]] = ...) -> None: ...

class CheckCompletionRequest(_message.Message):
    __slots__ = ("prompt", "initial_head", "current_head")
    PROMPT_FIELD_NUMBER: _ClassVar[int]
    INITIAL_HEAD_FIELD_NUMBER: _ClassVar[int]
    CURRENT_HEAD_FIELD_NUMBER: _ClassVar[int]
    prompt: str
    initial_head: _common_pb2.Image
    current_head: _common_pb2.Image
    def __init__(self, prompt: _Optional[str] = ..., initial_head: _Optional[_Union[_common_pb2.Image, _Mapping]] = ..., current_head: _Optional[_Union[_common_pb2.Image, _Mapping]] = ...) -> None: ...

class CheckCompletionReply(_message.Message):
    __slots__ = ("done", "reasoning", "trace")
    DONE_FIELD_NUMBER: _ClassVar[int]
    REASONING_FIELD_NUMBER: _ClassVar[int]
    TRACE_FIELD_NUMBER: _ClassVar[int]
    done: bool
    reasoning: str
    trace: PlannerTrace
    def __init__(self, done: _Optional[bool] = ..., reasoning: _Optional[str] = ..., trace: _Optional[_Union[PlannerTrace, _Mapping]] = ...) -> None: ...

class SetBackgroundRequest(_message.Message):
    __slots__ = ("head", "clear")
    HEAD_FIELD_NUMBER: _ClassVar[int]
    CLEAR_FIELD_NUMBER: _ClassVar[int]
    head: _common_pb2.Image
    clear: bool
    def __init__(self, head: _Optional[_Union[_common_pb2.Image, _Mapping]] = ..., clear: _Optional[bool] = ...) -> None: ...

class Background(_message.Message):
    __slots__ = ("held", "used", "backend", "width", "height")
    HELD_FIELD_NUMBER: _ClassVar[int]
    USED_FIELD_NUMBER: _ClassVar[int]
    BACKEND_FIELD_NUMBER: _ClassVar[int]
    WIDTH_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_FIELD_NUMBER: _ClassVar[int]
    held: bool
    used: bool
    backend: str
    width: int
    height: int
    def __init__(self, held: _Optional[bool] = ..., used: _Optional[bool] = ..., backend: _Optional[str] = ..., width: _Optional[int] = ..., height: _Optional[int] = ...) -> None: ...
