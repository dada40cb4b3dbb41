"""Prometheus metrics shared by the gRPC interceptor and the HTTP middleware of a service process."""

from __future__ import annotations

from prometheus_client import CONTENT_TYPE_LATEST, Counter, Histogram, generate_latest

REQUESTS = Counter("dexgrasp_requests_total", "Requests handled", ["service", "transport", "method", "code"])
LATENCY = Histogram(
    "dexgrasp_request_latency_seconds", "Request latency", ["service", "transport", "method"],
    buckets=(0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.15, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0),
)


def observe(service: str, transport: str, method: str, code: str, seconds: float) -> None:
    REQUESTS.labels(service, transport, method, code).inc()
    LATENCY.labels(service, transport, method).observe(seconds)


def exposition() -> tuple[bytes, str]:
    return generate_latest(), CONTENT_TYPE_LATEST
