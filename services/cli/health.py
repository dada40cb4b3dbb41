"""Health probes of running services over grpc.health.v1 (no credentials needed)."""

from __future__ import annotations

import time

import grpc
from grpc_health.v1 import health_pb2, health_pb2_grpc


def probe(address: str, timeout_s: float = 1.0) -> str:
    """"SERVING", "NOT_SERVING", or "DOWN (<why>)" for host:port."""
    try:
        with grpc.insecure_channel(address) as channel:
            reply = health_pb2_grpc.HealthStub(channel).Check(health_pb2.HealthCheckRequest(), timeout=timeout_s)
            return health_pb2.HealthCheckResponse.ServingStatus.Name(reply.status)
    except grpc.RpcError as err:
        return f"DOWN ({err.code().name})"


def wait_serving(address: str, timeout_s: float, alive=lambda: True) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and alive():
        if probe(address, 0.5) == "SERVING":
            return True
        time.sleep(0.2)
    return False
