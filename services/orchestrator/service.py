"""Assembly of the orchestrator: settings → the four dependencies (local or remote) → `Orchestrator` → parts."""

from __future__ import annotations

from dexgrasp_client.orchestrator import OrchestratorClient
from services.common.process import ServiceParts

from .core import Orchestrator
from .grpc_service import SERVICE_NAMES, add_to_server
from .http_api import add_routes
from .loop import LoopSettings, Services
from .settings import DEPENDENCIES
from .settings import OrchestratorSettings as Settings
from .store import open_store

__all__ = ["Settings", "build", "build_core", "client"]


def _dependency(name: str, settings: Settings):
    from services.registry import SERVICES, resolve

    target = getattr(settings, name)
    if not target:
        theirs = SERVICES[name].settings()
        target = f"grpc://{theirs.host}:{theirs.grpc_port}"
    token = settings.dependency_token.get_secret_value() if settings.dependency_token else None
    return resolve(name, target, token=token)


def build_core(settings: Settings) -> Orchestrator:
    services = Services(**{name: _dependency(name, settings) for name in DEPENDENCIES})
    loop = LoopSettings(max_steps_per_attempt=settings.max_steps_per_attempt, grasp_closure=settings.grasp_closure,
                        lift_steps=settings.lift_steps, held_shortfall=settings.held_shortfall,
                        robot_masks=settings.robot_masks,
                        execute_steps=settings.execute_steps, retries=settings.retries,
                        retry_backoff_s=settings.retry_backoff_s, seed=settings.seed)
    return Orchestrator(services, open_store(settings.store), loop,
                        max_attempts_per_grasp=settings.max_attempts_per_grasp, max_grasps=settings.max_grasps,
                        max_queue=settings.max_queue)


def build(settings: Settings) -> ServiceParts:
    orchestrator = build_core(settings)
    return ServiceParts(title="dexgrasp orchestrator", grpc_names=SERVICE_NAMES,
                        add_servicers=lambda server: add_to_server(server, orchestrator),
                        http_routes=lambda app: add_routes(app, orchestrator), close=orchestrator.close)


def client(target: str, *, token: str | None = None) -> OrchestratorClient:
    return OrchestratorClient(target, token=token)
