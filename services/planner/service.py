"""Assembly of the planner service: settings → backend → `Planner` → gRPC/HTTP parts."""

from __future__ import annotations

from dexgrasp_client import codec
from dexgrasp_client.errors import InvalidArgument
from dexgrasp_client.planner import PlannerClient
from services.common.process import ServiceParts

from .core import Planner
from .grpc_service import SERVICE_NAMES, add_to_server
from .http_api import add_routes
from .settings import PlannerSettings as Settings

__all__ = ["Settings", "build", "build_backend", "build_core", "client"]


def _background(path: str):
    if not path:
        return None
    try:
        data = open(path, "rb").read()
    except OSError as exc:
        raise InvalidArgument(f"background_image {path!r}: {exc.strerror}") from None
    return codec.decode_image_file(data, f"background_image {path!r}")


def build_backend(settings: Settings):
    if settings.backend == "openai":
        from .openai_backend import OpenAIBackend

        key = settings.openai_api_key.get_secret_value() if settings.openai_api_key else None
        return OpenAIBackend(settings.openai_base_url, settings.openai_model, api_key=key,
                             coordinates=settings.coordinates, temperature=settings.temperature,
                             max_tokens=settings.max_tokens, connect_timeout_s=settings.connect_timeout_s,
                             read_timeout_s=settings.read_timeout_s, retries=settings.retries,
                             backoff_s=settings.backoff_s, structured_output=settings.structured_output,
                             image_format=settings.image_format)
    if settings.backend == "oracle":
        from dexgrasp_client.robot import RobotClient

        from .oracle_backend import OracleBackend

        robot = RobotClient(settings.oracle_robot_target)
        return OracleBackend(lambda: robot.ground_truth(), on_close=robot.close)
    from .embedded_backend import EmbeddedBackend
    from .embedding import Embedder

    return EmbeddedBackend(settings.workspace, background=_background(settings.background_image),
                           embedder=Embedder(settings.embedding_model_dir or None))


def build_core(settings: Settings) -> Planner:
    return Planner(build_backend(settings), settings.workspace)


def build(settings: Settings) -> ServiceParts:
    planner = build_core(settings)
    return ServiceParts(title="dexgrasp planner", grpc_names=SERVICE_NAMES,
                        add_servicers=lambda server: add_to_server(server, planner),
                        http_routes=lambda app: add_routes(app, planner), close=planner.close)


def client(target: str, *, token: str | None = None) -> PlannerClient:
    return PlannerClient(target, token=token)
