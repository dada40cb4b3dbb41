"""gRPC server interceptors: bearer-token auth, request ids, error mapping, metrics and access logs.

Error mapping lives here so that no servicer catches exceptions itself: a `DexgraspError` becomes its status
code with its message; anything else becomes INTERNAL with the request id only (the traceback stays in the
server log, never on the wire).
"""

from __future__ import annotations

import contextlib
import hmac
import logging
import time
import uuid
from typing import Callable

import grpc

from dexgrasp_client.errors import DexgraspError

from . import metrics
from .logs import log_fields, request_id

log = logging.getLogger("dexgrasp.rpc")

# Health checks must answer without credentials so that orchestrators (compose, k8s) can probe.
_OPEN_PREFIXES = ("/grpc.health.v1.Health/",)


def _wrap_handler(handler: grpc.RpcMethodHandler, wrap: Callable) -> grpc.RpcMethodHandler:
    if handler.unary_unary:
        return grpc.unary_unary_rpc_method_handler(wrap(handler.unary_unary, False), handler.request_deserializer,
                                                   handler.response_serializer)
    if handler.unary_stream:
        return grpc.unary_stream_rpc_method_handler(wrap(handler.unary_stream, True), handler.request_deserializer,
                                                    handler.response_serializer)
    if handler.stream_unary:
        return grpc.stream_unary_rpc_method_handler(wrap(handler.stream_unary, False),
                                                    handler.request_deserializer, handler.response_serializer)
    return grpc.stream_stream_rpc_method_handler(wrap(handler.stream_stream, True), handler.request_deserializer,
                                                 handler.response_serializer)


class AuthInterceptor(grpc.ServerInterceptor):
    """Rejects calls without `authorization: Bearer <token>` (health checks excepted)."""

    def __init__(self, token: str) -> None:
        self._expected = f"Bearer {token}".encode()

    def intercept_service(self, continuation, details):
        if details.method.startswith(_OPEN_PREFIXES):
            return continuation(details)
        given = dict(details.invocation_metadata or ()).get("authorization", "")
        if hmac.compare_digest(given.encode(), self._expected):
            return continuation(details)
        reason = "missing bearer token" if not given else "invalid bearer token"

        def deny(request_or_iterator, context):
            context.abort(grpc.StatusCode.UNAUTHENTICATED, f"{reason}: send metadata 'authorization: Bearer <token>'")

        handler = continuation(details)
        if handler is None:
            return None
        return _wrap_handler(handler, lambda fn, streaming: deny)


class ObservabilityInterceptor(grpc.ServerInterceptor):
    """Request id, error mapping, metrics and an access log line for every call."""

    def __init__(self, service: str) -> None:
        self.service = service

    def intercept_service(self, continuation, details):
        handler = continuation(details)
        if handler is None:
            return None
        method = details.method
        rid = dict(details.invocation_metadata or ()).get("x-request-id") or uuid.uuid4().hex[:16]

        def wrap(fn, streaming: bool):
            if streaming:
                def run_stream(request, context):
                    with self._observed(context, method, rid):
                        yield from fn(request, context)
                return run_stream

            def run(request, context):
                with self._observed(context, method, rid):
                    return fn(request, context)
            return run

        return _wrap_handler(handler, wrap)

    @contextlib.contextmanager
    def _observed(self, context: grpc.ServicerContext, method: str, rid: str):
        """Request id in the logs and trailers; any failure mapped to its status; the call counted and timed."""
        token = request_id.set(rid)
        start, code = time.perf_counter(), "OK"
        context.set_trailing_metadata((("x-request-id", rid),))
        try:
            yield
        except Exception as exc:  # noqa: BLE001 - every failure is mapped, logged and counted
            status, message = self._status(exc, context, method, rid)
            code = status.name
            context.abort(status, message)
        finally:
            self._record(method, code, start)
            request_id.reset(token)

    def _status(self, exc: Exception, context: grpc.ServicerContext, method: str,
                rid: str) -> tuple[grpc.StatusCode, str]:
        """The status and message a failure maps to; logs it."""
        already = context.code()
        if already is not None and already != grpc.StatusCode.OK:  # the servicer aborted by itself
            return already, context.details() or ""
        if isinstance(exc, DexgraspError):
            log.info("request failed", extra=log_fields(method=method, code=exc.code, error=str(exc)))
            return grpc.StatusCode[exc.code], str(exc)
        log.error("unhandled error", exc_info=exc, extra=log_fields(method=method))
        return grpc.StatusCode.INTERNAL, f"internal error in {method} (request id {rid}); see the server log"

    def _record(self, method: str, code: str, start: float) -> None:
        elapsed = time.perf_counter() - start
        metrics.observe(self.service, "grpc", method, code, elapsed)
        log.debug("rpc", extra=log_fields(method=method, code=code, ms=round(elapsed * 1e3, 2)))
