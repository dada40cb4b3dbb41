"""dexgrasp's robot-side SDK: typed contracts (`v1`), codecs, and a gRPC client per service.

Depends on grpcio, protobuf, numpy and pillow only — no torch, mujoco or service code — so a robot installs it
alone (`pip install ./clients`).
"""

from .errors import DexgraspError, FailedPrecondition, InvalidArgument, NotFound, Unavailable
from .types import ActionChunk, Observation, Timing

__all__ = ["ActionChunk", "DexgraspError", "FailedPrecondition", "InvalidArgument", "NotFound", "Observation",
           "Timing", "Unavailable"]
