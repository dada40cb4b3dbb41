"""Assembly of the robot-driver service: settings → emulator backend → driver → gRPC/HTTP parts."""

from __future__ import annotations

from dexgrasp_client.errors import InvalidArgument
from dexgrasp_client.robot import RobotClient
from services.common.process import ServiceParts

from .backend import ThreadBound
from .driver import RobotDriver
from .grpc_service import SERVICE_NAMES, add_to_server
from .settings import RobotSettings as Settings

__all__ = ["Settings", "build", "build_core", "client"]


def _camera_sizes(settings: Settings) -> dict[str, tuple[int, int]]:
    sizes = {}
    for cam in ("head", "wrist"):
        w, h = getattr(settings, f"{cam}_width"), getattr(settings, f"{cam}_height")
        if (w == 0) != (h == 0):
            raise InvalidArgument(f"{cam}_width and {cam}_height go together, got {w}×{h}")
        if w:
            sizes[cam] = (w, h)
    return sizes


def build_core(settings: Settings) -> RobotDriver:
    from sim_robot.scene import load_scenes
    from sim_robot.splits import generate

    from .sim_backend import SimBackend

    if settings.scene_file:
        scene = load_scenes(settings.scene_file)[0]
    else:
        scene = generate(settings.scene_split, 1, settings.scene_seed)[0]
    backend = ThreadBound.create(SimBackend, scene, camera_sizes=_camera_sizes(settings), seed=settings.scene_seed)
    return RobotDriver(backend, clock=settings.clock, watchdog_s=settings.watchdog_s,
                       lease_timeout_s=settings.lease_timeout_s)


def build(settings: Settings) -> ServiceParts:
    driver = build_core(settings)
    return ServiceParts(title="dexgrasp robot driver", grpc_names=SERVICE_NAMES,
                        add_servicers=lambda server: add_to_server(server, driver), close=driver.close)


def client(target: str, *, token: str | None = None) -> RobotClient:
    return RobotClient(target, token=token)
