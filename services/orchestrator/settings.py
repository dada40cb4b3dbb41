"""Settings of the orchestrator (env DEXGRASP_ORCHESTRATOR_*, or the `orchestrator:` section of DEXGRASP_CONFIG)."""

from __future__ import annotations

from typing import ClassVar

from pydantic import Field, SecretStr, field_validator

from services.common.settings import ServiceSettings

from .loop import LoopSettings

DEPENDENCIES = ("robot", "planner", "perception", "controller")


class OrchestratorSettings(ServiceSettings):
    service_name: ClassVar[str] = "orchestrator"
    grpc_port: int = 50056
    http_port: int = 8056

    # Where each dependency is: "" (the default) the address its own settings give, as `dexgrasp up` and
    # compose start it; "local" its core in this process; or grpc://HOST:PORT.
    robot: str = ""
    planner: str = ""
    perception: str = ""
    controller: str = ""
    dependency_token: SecretStr | None = None  # bearer token for the dependencies (compose shares one)

    store: str = "memory"  # or redis://HOST:PORT/DB: tasks and events survive a restart, shared by replicas
    max_queue: int = Field(100, ge=1)
    max_attempts_per_grasp: int = Field(3, ge=1, le=20)  # a request's 0 means these
    max_grasps: int = Field(10, ge=1, le=100)

    max_steps_per_attempt: int = Field(200, ge=1)
    grasp_closure: float = Field(0.8, gt=0, le=1)
    lift_steps: int = Field(20, ge=1)
    held_shortfall: float = Field(LoopSettings.held_shortfall, ge=0, le=1)
    robot_masks: bool = True
    execute_steps: int = Field(0, ge=0)
    retries: int = Field(3, ge=0)
    retry_backoff_s: float = Field(0.5, ge=0)
    seed: int = 0

    @field_validator(*DEPENDENCIES)
    @classmethod
    def _target(cls, value: str) -> str:
        if value not in ("", "local") and not value.startswith(("grpc://", "grpcs://")):
            raise ValueError(f"{value!r}: expected '' (the stack's address), 'local' or grpc://HOST:PORT")
        return value
