"""Channels and calls to a dexgrasp service: size limits, bearer token, deadlines, typed errors, bounded retries.

A target is `grpc://host:port` (plaintext) or `grpcs://host:port` (TLS). Retries are only for calls the
caller marks idempotent, only on UNAVAILABLE, with exponential backoff and a fixed number of tries, so a
client never retries forever.
"""

from __future__ import annotations

import time
import uuid
from dataclasses import dataclass
from typing import Any, Callable
from urllib.parse import urlparse

import grpc

from .errors import InvalidArgument, from_rpc_error

DEFAULT_MAX_MESSAGE_MB = 64


@dataclass(frozen=True)
class Endpoint:
    host: str
    port: int
    tls: bool

    @property
    def address(self) -> str:
        return f"{self.host}:{self.port}"

    @classmethod
    def parse(cls, target: str) -> "Endpoint":
        url = urlparse(target)
        if url.scheme not in ("grpc", "grpcs") or not url.hostname or not url.port:
            raise InvalidArgument(f"target {target!r}: expected grpc://HOST:PORT or grpcs://HOST:PORT")
        return cls(url.hostname, url.port, url.scheme == "grpcs")


def open_channel(target: str, *, max_message_mb: int = DEFAULT_MAX_MESSAGE_MB,
                 root_certificates: bytes | None = None) -> grpc.Channel:
    endpoint = Endpoint.parse(target)
    size = max_message_mb * 1024 * 1024
    options = [("grpc.max_send_message_length", size), ("grpc.max_receive_message_length", size)]
    if endpoint.tls:
        creds = grpc.ssl_channel_credentials(root_certificates)
        return grpc.secure_channel(endpoint.address, creds, options=options)
    return grpc.insecure_channel(endpoint.address, options=options)


class Caller:
    """Invokes stub methods with metadata, a deadline and error mapping; shared by every service client."""

    def __init__(self, channel: grpc.Channel, service: str, *, token: str | None = None, timeout_s: float = 30.0,
                 retries: int = 3, backoff_s: float = 0.2) -> None:
        self.channel = channel
        self.service = service
        self.timeout_s = timeout_s
        self.retries = retries
        self.backoff_s = backoff_s
        self._auth = (("authorization", f"Bearer {token}"),) if token else ()

    def metadata(self) -> tuple[tuple[str, str], ...]:
        return (*self._auth, ("x-request-id", uuid.uuid4().hex[:16]))

    def __call__(self, method: Callable, request: Any, *, idempotent: bool = False,
                 timeout_s: float | None = None) -> Any:
        name = _method_name(self.service, method)
        tries = 1 + (self.retries if idempotent else 0)
        for attempt in range(tries):
            try:
                return method(request, timeout=timeout_s or self.timeout_s, metadata=self.metadata())
            except grpc.RpcError as err:
                if err.code() == grpc.StatusCode.UNAVAILABLE and attempt + 1 < tries:
                    time.sleep(self.backoff_s * (2 ** attempt))
                    continue
                raise from_rpc_error(err, name) from None
        raise AssertionError("unreachable")

    def stream(self, method: Callable, request: Any, *, timeout_s: float | None = None):
        """Iterates a server stream, mapping errors; `timeout_s=None` means no deadline."""
        name = _method_name(self.service, method)
        try:
            yield from method(request, timeout=timeout_s, metadata=self.metadata())
        except grpc.RpcError as err:
            raise from_rpc_error(err, name) from None

    def close(self) -> None:
        self.channel.close()


def _method_name(service: str, method: Callable) -> str:
    """"Robot.Observe" for error messages (grpc keeps the path on its multi-callables)."""
    path = getattr(method, "_method", b"")
    path = path.decode(errors="ignore") if isinstance(path, bytes) else str(path)
    return f"{service}.{path.rsplit('/', 1)[-1] or 'call'}"
