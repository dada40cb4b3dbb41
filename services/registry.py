"""The services this installation has, by name: how to build each one, locally or as a client.

`dexgrasp up`, `dexgrasp serve`, the resolver and the docker-compose test all read this list, so the CLI,
compose and configuration cannot drift apart. A later service is added here and nowhere else.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from types import ModuleType
from typing import Any

from dexgrasp_client.errors import InvalidArgument


@dataclass(frozen=True)
class ServiceEntry:
    name: str
    module: str  # a module with `Settings`, `build_core(settings)`, `build(settings) -> ServiceParts`, `client(...)`
    depends_on: tuple[str, ...] = ()

    def load(self) -> ModuleType:
        return importlib.import_module(self.module)

    def settings(self, **overrides: Any):
        return self.load().Settings(**overrides)


SERVICES: dict[str, ServiceEntry] = {
    entry.name: entry
    for entry in (
        ServiceEntry("robot", "services.robot.service"),
        ServiceEntry("planner", "services.planner.service"),
        ServiceEntry("perception", "services.perception.service"),
        ServiceEntry("features", "services.features.service"),
        ServiceEntry("controller", "services.controller.service"),
        ServiceEntry("orchestrator", "services.orchestrator.service",
                     depends_on=("robot", "planner", "perception", "controller")),
    )
}


def entry(name: str) -> ServiceEntry:
    if name not in SERVICES:
        import difflib

        near = difflib.get_close_matches(name, SERVICES, n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise InvalidArgument(f"unknown service {name!r}{hint}; available: {sorted(SERVICES)}")
    return SERVICES[name]


def resolve(name: str, target: str = "local", *, token: str | None = None, **settings: Any):
    """The service's API: its core in-process for "local", its gRPC client for "grpc://host:port"."""
    service = entry(name)
    module = service.load()
    if target == "local":
        return module.build_core(module.Settings(**settings))
    if target.startswith(("grpc://", "grpcs://")):
        return module.client(target, token=token)
    raise InvalidArgument(f"{name} target {target!r}: expected 'local' or grpc://HOST:PORT")
