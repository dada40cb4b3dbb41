"""Assembly of the perception service: settings → backends → core → gRPC/HTTP parts."""

from __future__ import annotations

from dexgrasp_client.perception import PerceptionClient
from services.common.process import ServiceParts

from .backends import build_segmenter, build_tracker
from .core import Perception
from .grpc_service import SERVICE_NAMES, add_to_server
from .http_api import add_routes
from .settings import PerceptionSettings as Settings

__all__ = ["Settings", "build", "build_core", "client"]


def build_core(settings: Settings) -> Perception:
    return Perception(build_segmenter(settings), build_tracker(settings), max_sessions=settings.max_sessions,
                      session_idle_s=settings.session_idle_s)


def build(settings: Settings) -> ServiceParts:
    perception = build_core(settings)
    return ServiceParts(title="dexgrasp perception", grpc_names=SERVICE_NAMES,
                        add_servicers=lambda server: add_to_server(server, perception),
                        http_routes=lambda app: add_routes(app, perception), close=perception.close)


def client(target: str, *, token: str | None = None) -> PerceptionClient:
    return PerceptionClient(target, token=token)
