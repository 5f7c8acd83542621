"""The client's errors, mapped from HTTP statuses and gRPC codes."""

from __future__ import annotations


class GraspServiceError(Exception):
    """Any error of the client.

    Attributes:
        code: The service's error code (``invalid_screw``, ``object_too_wide``, ...) or a client one.
        message: What went wrong and what to do.
        field: The request field at fault, or ``None``.
        status: HTTP status (or the gRPC code's HTTP equivalent), ``None`` for transport errors.
    """

    def __init__(self, message: str, *, code: str = "error", field: str | None = None, status: int | None = None):
        super().__init__(message)
        self.message = message
        self.code = code
        self.field = field
        self.status = status

    def __repr__(self) -> str:
        return f"{type(self).__name__}(code={self.code!r}, status={self.status}, field={self.field!r})"


class BadRequestError(GraspServiceError):
    """The service refused the request's content (4xx, gRPC INVALID_ARGUMENT)."""


class AuthenticationError(GraspServiceError):
    """Missing or wrong bearer token (401, UNAUTHENTICATED)."""


class PayloadTooLargeError(GraspServiceError):
    """The cloud or body is over the service's limit (413, RESOURCE_EXHAUSTED)."""


class ServiceUnavailableError(GraspServiceError):
    """The service is loading or overloaded (503, UNAVAILABLE); retried automatically."""


class RequestTimeoutError(GraspServiceError):
    """The request took too long (504, DEADLINE_EXCEEDED, or the client's own timeout)."""


class ServerError(GraspServiceError):
    """An unexpected failure on the service's side (5xx, INTERNAL)."""


class TransportError(GraspServiceError):
    """The service could not be reached (connection refused, reset, DNS)."""


def error_for_status(status: int, body: object) -> GraspServiceError:
    """The error for an HTTP status and its JSON body ``{"error": {"code", "message", "field"}}``."""
    error = body.get("error", {}) if isinstance(body, dict) else {}
    code = str(error.get("code", f"http_{status}"))
    message = str(error.get("message", f"HTTP {status}"))
    field = error.get("field")
    kind: type[GraspServiceError]
    if status == 401:
        kind = AuthenticationError
    elif status == 413:
        kind = PayloadTooLargeError
    elif status == 503:
        kind = ServiceUnavailableError
    elif status == 504:
        kind = RequestTimeoutError
    elif 400 <= status < 500:
        kind = BadRequestError
    else:
        kind = ServerError
    return kind(message, code=code, field=field if isinstance(field, str) else None, status=status)
