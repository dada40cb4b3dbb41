"""Settings of the robot-driver service (env DEXGRASP_ROBOT_*, or the `robot:` section of DEXGRASP_CONFIG)."""

from __future__ import annotations

from typing import ClassVar, Literal

from services.common.settings import ServiceSettings


class RobotSettings(ServiceSettings):
    service_name: ClassVar[str] = "robot"
    grpc_port: int = 50051
    http_port: int = 8051

    clock: Literal["realtime", "lockstep"] = "realtime"
    watchdog_s: float = 0.5  # hold position when no command arrives for this long (real time)
    lease_timeout_s: float = 30.0  # a controller silent this long loses its lease
    scene_file: str = ""  # a scene file (docs/scenes.md); empty: generate one from scene_split
    scene_split: str = "train"
    scene_seed: int = 0
    head_width: int = 0  # 0: the robot spec's camera size
    head_height: int = 0
    wrist_width: int = 0
    wrist_height: int = 0
