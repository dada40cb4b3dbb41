"""One exception hierarchy for every dexgrasp part, mapped to gRPC / HTTP status only at the service edge.

Each class names its gRPC status code as a string (no grpc import), so service cores raise these without
depending on a transport; the gRPC interceptor and the HTTP handlers do the mapping.
"""

from __future__ import annotations


class DexgraspError(Exception):
    """Base class; `code` is the gRPC status a service answers with, `http_status` the HTTP one."""

    code: str = "INTERNAL"
    http_status: int = 500


class InvalidArgument(DexgraspError, ValueError):
    code = "INVALID_ARGUMENT"
    http_status = 422


class NotFound(DexgraspError, KeyError):
    code = "NOT_FOUND"
    http_status = 404

    def __str__(self) -> str:  # KeyError quotes its message; we want it readable
        return str(self.args[0]) if self.args else ""


class FailedPrecondition(DexgraspError):
    code = "FAILED_PRECONDITION"
    http_status = 409


class ResourceExhausted(DexgraspError):
    code = "RESOURCE_EXHAUSTED"
    http_status = 429


class Unavailable(DexgraspError):
    """A dependency is down or overloaded; safe to retry later."""

    code = "UNAVAILABLE"
    http_status = 503


class DeadlineExceeded(DexgraspError):
    code = "DEADLINE_EXCEEDED"
    http_status = 504


class Unauthenticated(DexgraspError):
    code = "UNAUTHENTICATED"
    http_status = 401


class Unimplemented(DexgraspError):
    code = "UNIMPLEMENTED"
    http_status = 501


class Cancelled(DexgraspError):
    code = "CANCELLED"
    http_status = 499


_BY_CODE: dict[str, type[DexgraspError]] = {
    cls.code: cls
    for cls in (InvalidArgument, NotFound, FailedPrecondition, ResourceExhausted, Unavailable, DeadlineExceeded,
                Unauthenticated, Unimplemented, Cancelled)
}


def from_rpc_error(err, what: str) -> DexgraspError:
    """The typed error a client raises for a failed `grpc.RpcError`, so callers catch the same classes local
    or remote."""
    code = err.code().name if hasattr(err, "code") else "UNKNOWN"
    details = err.details() if hasattr(err, "details") else str(err)
    cls = _BY_CODE.get(code, DexgraspError)
    exc = cls(f"{what}: {details}")
    exc.code = code
    return exc
