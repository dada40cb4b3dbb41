"""Settings of the controller service (env DEXGRASP_CONTROLLER_*, or the `controller:` section of DEXGRASP_CONFIG)."""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar

from pydantic import SecretStr, field_validator

from services.common.settings import ServiceSettings

# The checkpoint shipped with the repository for the emulator (see the README's controller section).
DEFAULT_CHECKPOINT = Path(__file__).resolve().parent / "checkpoints" / "sim-default"
FEATURES_LOCAL = "local"


class ControllerSettings(ServiceSettings):
    service_name: ClassVar[str] = "controller"
    grpc_port: int = 50055
    http_port: int = 8055

    checkpoint: Path = DEFAULT_CHECKPOINT  # a directory written by `dexgrasp train`
    device: str = "cpu"  # torch device: "cpu", "cuda", "cuda:1", ...
    max_batch: int = 8  # requests denoised together at most
    max_wait_ms: float = 5.0  # how long the first request of a batch waits for companions
    queue_size: int = 64  # requests waiting beyond this are refused with RESOURCE_EXHAUSTED
    execute_steps: int = 0  # receding horizon advertised to clients; 0: the checkpoint's
    noise_scale: float | None = None  # DDIM's starting-noise scale (ControllerConfig.noise_scale); None: the checkpoint's
    inference_steps: int | None = None  # DDIM steps per chunk; None: the checkpoint's
    features: str = FEATURES_LOCAL  # image encoder in-process ("local") or a features service (grpc://HOST:PORT)
    features_token: SecretStr | None = None  # bearer token for that features service
    # Intra-op threads of the inference worker; 0: torch's default (one per core). On a CPU shared with other
    # busy processes, 1 avoids OpenMP threads spinning against each other (see benchmarks/bench_controller.py).
    torch_threads: int = 0

    @field_validator("features")
    @classmethod
    def _features_target(cls, value: str) -> str:
        if value != FEATURES_LOCAL and not value.startswith(("grpc://", "grpcs://")):
            raise ValueError(f"features {value!r}: expected {FEATURES_LOCAL!r} or grpc://HOST:PORT")
        return value

    @field_validator("max_batch", "queue_size")
    @classmethod
    def _positive(cls, value: int) -> int:
        if value < 1:
            raise ValueError(f"must be ≥ 1, got {value}")
        return value

    @field_validator("max_wait_ms")
    @classmethod
    def _non_negative(cls, value: float) -> float:
        if value < 0:
            raise ValueError(f"must be ≥ 0, got {value}")
        return value
