"""gRPC server bootstrap: size limits, thread pool, interceptors, health, reflection, graceful shutdown."""

from __future__ import annotations

import logging
from concurrent import futures
from typing import Callable, Iterable

import grpc
from grpc_health.v1 import health, health_pb2, health_pb2_grpc
from grpc_reflection.v1alpha import reflection

from .interceptors import AuthInterceptor, ObservabilityInterceptor
from .settings import ServiceSettings

log = logging.getLogger("dexgrasp.server")


def channel_options(max_message_bytes: int) -> list[tuple[str, int]]:
    """Explicit limits for both directions; the 4 MB default rejects a 640×480 image pair."""
    return [
        ("grpc.max_send_message_length", max_message_bytes),
        ("grpc.max_receive_message_length", max_message_bytes),
    ]


class GrpcServer:
    """A started gRPC server with health and reflection; `stop()` drains in-flight calls first."""

    def __init__(self, settings: ServiceSettings, service_names: Iterable[str],
                 add_servicers: Callable[[grpc.Server], None]) -> None:
        self.settings = settings
        interceptors: list[grpc.ServerInterceptor] = []
        if settings.auth_token is not None:
            interceptors.append(AuthInterceptor(settings.auth_token.get_secret_value()))
        interceptors.append(ObservabilityInterceptor(settings.service_name))
        self.server = grpc.server(
            futures.ThreadPoolExecutor(max_workers=settings.workers, thread_name_prefix=f"{settings.service_name}-rpc"),
            interceptors=interceptors,
            options=channel_options(settings.max_message_bytes),
            maximum_concurrent_rpcs=max(settings.workers * 8, 64),
        )
        add_servicers(self.server)
        self.health = health.HealthServicer(experimental_non_blocking=True)
        health_pb2_grpc.add_HealthServicer_to_server(self.health, self.server)
        names = list(service_names)
        reflection.enable_server_reflection([*names, health.SERVICE_NAME, reflection.SERVICE_NAME], self.server)
        address = f"{settings.host}:{settings.grpc_port}"
        if settings.tls_cert is not None:
            creds = grpc.ssl_server_credentials([(settings.tls_key.read_bytes(), settings.tls_cert.read_bytes())])
            self.port = self.server.add_secure_port(address, creds)
        else:
            self.port = self.server.add_insecure_port(address)
        if self.port == 0:
            raise OSError(f"cannot bind gRPC server to {address}")
        self._names = names

    def start(self) -> "GrpcServer":
        self.server.start()
        for name in ("", *self._names):
            self.health.set(name, health_pb2.HealthCheckResponse.SERVING)
        log.info(f"gRPC listening on {self.settings.host}:{self.port}")
        return self

    def stop(self, grace: float | None = None) -> None:
        """Reports NOT_SERVING first so that probes stop routing here, then drains for `grace` seconds."""
        self.health.enter_graceful_shutdown()
        self.server.stop(self.settings.shutdown_grace_s if grace is None else grace).wait()

    def wait(self, timeout: float | None = None) -> bool:
        return self.server.wait_for_termination(timeout)
