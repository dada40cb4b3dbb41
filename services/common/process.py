"""Runs one service as a process: settings printed, gRPC and HTTP started, stopped cleanly on SIGTERM/SIGINT."""

from __future__ import annotations

import logging
import signal
import threading
from dataclasses import dataclass, field
from typing import Callable

import grpc
from fastapi import FastAPI

from .grpc_server import GrpcServer
from .http_app import HttpServer, build_app
from .logs import setup_logging
from .settings import ServiceSettings

log = logging.getLogger("dexgrasp.process")


@dataclass
class ServiceParts:
    """What a service contributes to its process: its gRPC servicers, optional HTTP routes, its core's close."""

    title: str
    grpc_names: tuple[str, ...]
    add_servicers: Callable[[grpc.Server], None]
    http_routes: Callable[[FastAPI], None] | None = None
    healthy: Callable[[], bool] = lambda: True
    close: Callable[[], None] = lambda: None
    extra: dict = field(default_factory=dict)


class RunningService:
    """A service's gRPC and HTTP servers, started; used by `serve` and by tests in-process."""

    def __init__(self, settings: ServiceSettings, parts: ServiceParts) -> None:
        self.settings = settings
        self.parts = parts
        self.grpc = GrpcServer(settings, parts.grpc_names, parts.add_servicers).start()
        self.http: HttpServer | None = None
        if settings.http_port or parts.http_routes is not None:
            app = build_app(settings, parts.title, parts.healthy)
            if parts.http_routes is not None:
                parts.http_routes(app)
            try:
                self.http = HttpServer(app, settings).start()
            except Exception:
                self.grpc.stop(0)
                raise

    @property
    def grpc_target(self) -> str:
        return f"grpc://{self.settings.host}:{self.grpc.port}"

    def stop(self) -> None:
        self.grpc.stop()
        if self.http is not None:
            self.http.stop()
        self.parts.close()


def serve(settings: ServiceSettings, build: Callable[[ServiceSettings], ServiceParts]) -> None:
    """Blocks until SIGTERM or SIGINT, then drains and exits."""
    setup_logging(settings.service_name, settings.log_level, settings.log_format)
    log.info(f"starting {settings.service_name} with settings: {settings.describe()}")
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    running = RunningService(settings, build(settings))
    http = f", HTTP on {settings.host}:{running.http.port}" if running.http else ""
    log.info(f"{settings.service_name} ready: gRPC on {settings.host}:{running.grpc.port}{http}")
    stop.wait()
    log.info(f"{settings.service_name} shutting down")
    running.stop()
    log.info(f"{settings.service_name} stopped")
