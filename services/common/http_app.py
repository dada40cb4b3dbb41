"""The HTTP side every service process has: /healthz, /metrics, request ids, errors as JSON, OpenAPI.

Services with an HTTP API add their routes to the app this builds; the others get health and metrics only.
"""

from __future__ import annotations

import hmac
import logging
import threading
import time
import uuid
from typing import Callable

import uvicorn
from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response

from dexgrasp_client.errors import DexgraspError

from . import metrics
from .logs import request_id
from .settings import ServiceSettings

log = logging.getLogger("dexgrasp.http")
_OPEN_PATHS = ("/healthz", "/metrics")


def build_app(settings: ServiceSettings, title: str, health: Callable[[], bool] = lambda: True,
              version: str = "v1") -> FastAPI:
    app = FastAPI(title=title, version=version)
    token = settings.auth_token.get_secret_value() if settings.auth_token else None
    service = settings.service_name

    @app.middleware("http")
    async def observe(request: Request, call_next):
        rid = request.headers.get("x-request-id") or uuid.uuid4().hex[:16]
        ctx = request_id.set(rid)
        start = time.perf_counter()
        response: Response | None = None
        try:
            given = request.headers.get("authorization", "")
            if token and request.url.path not in _OPEN_PATHS and not hmac.compare_digest(
                    given.encode(), f"Bearer {token}".encode()):
                response = JSONResponse({"error": "missing or invalid bearer token", "request_id": rid}, 401)
            else:
                response = await call_next(request)
            response.headers["x-request-id"] = rid
            return response
        finally:
            path = getattr(request.scope.get("route"), "path", request.url.path)
            code = str(response.status_code) if response is not None else "500"
            metrics.observe(service, "http", f"{request.method} {path}", code, time.perf_counter() - start)
            request_id.reset(ctx)

    @app.exception_handler(DexgraspError)
    async def dexgrasp_error(request: Request, exc: DexgraspError):
        return JSONResponse({"error": str(exc), "code": exc.code, "request_id": request_id.get()},
                            exc.http_status)

    @app.exception_handler(RequestValidationError)
    async def validation_error(request: Request, exc: RequestValidationError):
        problems = [f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in exc.errors()]
        return JSONResponse({"error": "; ".join(problems), "code": "INVALID_ARGUMENT",
                             "request_id": request_id.get()}, 422)

    @app.get("/healthz", tags=["ops"])
    def healthz() -> Response:
        ok = health()
        return JSONResponse({"status": "ok" if ok else "unavailable", "service": service}, 200 if ok else 503)

    @app.get("/metrics", tags=["ops"])
    def prometheus() -> Response:
        body, content_type = metrics.exposition()
        return Response(body, media_type=content_type)

    return app


class HttpServer:
    """uvicorn in a background thread, so one process serves gRPC and HTTP and stops both together."""

    def __init__(self, app: FastAPI, settings: ServiceSettings) -> None:
        ssl = {}
        if settings.tls_cert is not None:
            ssl = {"ssl_certfile": str(settings.tls_cert), "ssl_keyfile": str(settings.tls_key)}
        config = uvicorn.Config(app, host=settings.host, port=settings.http_port, log_config=None,
                                access_log=False, lifespan="off", **ssl)
        self.server = uvicorn.Server(config)
        self.server.install_signal_handlers = lambda: None  # the process's own handler stops both sides
        self.thread = threading.Thread(target=self.server.run, name=f"{settings.service_name}-http", daemon=True)

    def start(self, timeout: float = 10.0) -> "HttpServer":
        self.thread.start()
        deadline = time.monotonic() + timeout
        while not self.server.started:
            if not self.thread.is_alive() or time.monotonic() > deadline:
                raise OSError("HTTP server failed to start (port in use?)")
            time.sleep(0.01)
        return self

    @property
    def port(self) -> int:
        return self.server.servers[0].sockets[0].getsockname()[1]

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=10)
