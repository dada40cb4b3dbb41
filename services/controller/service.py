"""Assembly of the controller service: settings → checkpoint → `DiffusionPolicy` → batching core → gRPC."""

from __future__ import annotations

import logging

from dexgrasp_client.controller import ControllerClient
from dexgrasp_client.errors import FailedPrecondition
from services.common.process import ServiceParts

from .core import ControllerCore
from .grpc_service import SERVICE_NAMES, add_to_server
from .settings import DEFAULT_CHECKPOINT, FEATURES_LOCAL
from .settings import ControllerSettings as Settings

__all__ = ["Settings", "build", "build_core", "client", "load_policy", "parts"]

log = logging.getLogger("dexgrasp.controller")

TRAIN_HINT = ("train one with `dexgrasp train --preset cpu --data DIR --out DIR` (README, controller section) "
              "and point DEXGRASP_CONTROLLER_CHECKPOINT at its directory")


def load_policy(settings: Settings):
    """The `DiffusionPolicy` of the configured checkpoint; a clear error when there is none."""
    from .policy import DiffusionPolicy

    path = settings.checkpoint
    if not path.exists():
        shipped = " (the default: the checkpoint shipped for the emulator)" if path == DEFAULT_CHECKPOINT else ""
        raise FailedPrecondition(f"controller checkpoint {path}{shipped} does not exist; {TRAIN_HINT}")
    features = None
    if settings.features != FEATURES_LOCAL:
        from dexgrasp_client.features import FeaturesClient

        token = settings.features_token.get_secret_value() if settings.features_token else None
        features = FeaturesClient(settings.features, token=token)
    policy = DiffusionPolicy.from_checkpoint(path, device=settings.device, features=features)
    sampling = {k: v for k, v in (("noise_scale", settings.noise_scale),
                                  ("inference_steps", settings.inference_steps)) if v is not None}
    if sampling:
        policy.config = policy.config.replace(**sampling)  # checked like a preset's
    return policy


def build_core(settings: Settings) -> ControllerCore:
    policy = load_policy(settings)
    return ControllerCore(policy, max_batch=settings.max_batch, max_wait_ms=settings.max_wait_ms,
                          queue_size=settings.queue_size, execute_steps=settings.execute_steps,
                          on_batch=_record_batch, worker_init=inference_thread_setup(settings.torch_threads))


def inference_thread_setup(torch_threads: int):
    """Sets the inference thread's intra-op thread count (OpenMP's is per calling thread, so the rest of the
    process keeps its own); None for torch's default."""
    if not torch_threads:
        return None

    def setup() -> None:
        import torch

        torch.set_num_threads(torch_threads)

    return setup


def _record_batch(size: int, timing: dict[str, float]) -> None:
    from .metrics import BATCH_SIZE, STAGE_SECONDS

    BATCH_SIZE.observe(size)
    for stage, ms in timing.items():
        STAGE_SECONDS.labels(stage).observe(ms / 1e3)


def build(settings: Settings) -> ServiceParts:
    core = build_core(settings)
    desc = core.describe()
    log.info(f"controller model {desc.model_id!r} (preset {desc.preset}, H={desc.horizon}, "
             f"execute {desc.execute_steps}, {desc.inference_steps} DDIM steps, noise scale "
             f"{desc.noise_scale:g}) on {settings.device}, "
             f"batches of ≤{settings.max_batch} within {settings.max_wait_ms:g} ms")
    return parts(core)


def parts(core: ControllerCore) -> ServiceParts:
    """The process parts around an already built core (benchmarks serve a random-weight core this way)."""
    return ServiceParts(title="dexgrasp diffusion controller", grpc_names=SERVICE_NAMES,
                        add_servicers=lambda server: add_to_server(server, core), close=core.close,
                        extra={"core": core})


def client(target: str, *, token: str | None = None) -> ControllerClient:
    return ControllerClient(target, token=token)
