"""The project's one error hierarchy.

Every error screwgrasp raises on purpose derives from :class:`ScrewGraspError` and carries a
stable machine-readable ``code`` (the ``error.code`` of the HTTP body and of the gRPC details,
DESIGN.md section 9), a message that says what to do, and optionally the request ``field`` at
fault. Exceptions of other libraries (open3d, scipy, clarabel, cvxpy) are caught at the boundary
where they occur and re-raised as one of these with ``raise ... from exc``.

The core knows nothing of transports: the service maps each class to its HTTP status and gRPC
code in one table (:mod:`service.errors`). :class:`RequestError` marks the errors the caller
fixes by changing the request; the others are the service's (or the simulation's) own.
"""

from __future__ import annotations


class ScrewGraspError(Exception):
    """Base class of every error the project raises on purpose.

    Attributes:
        code: Stable snake_case error code, e.g. ``"invalid_screw"``.
        message: Human-readable text that says what went wrong and what to do.
        field: Dotted name of the request field at fault (``"screw.l"``), or ``None``.
    """

    code: str = "screwgrasp_error"

    def __init__(self, message: str, *, field: str | None = None, code: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.field = field
        if code is not None:
            self.code = code

    def to_dict(self) -> dict[str, str | None]:
        """Return the wire form ``{"code", "message", "field"}`` of DESIGN.md section 9."""
        return {"code": self.code, "message": self.message, "field": self.field}

    def __repr__(self) -> str:
        return f"{type(self).__name__}(code={self.code!r}, field={self.field!r}, message={self.message!r})"


class RequestError(ScrewGraspError):
    """An error the caller fixes by changing the request (a value, the cloud, the token, a size)."""

    code = "bad_request"


class InvalidInputError(RequestError):
    """A request value has the wrong shape, type or range."""

    code = "invalid_input"


class InvalidScrewError(InvalidInputError):
    """The task screw is not a valid line: zero or non-unit ``l``, or ``l . m != 0``."""

    code = "invalid_screw"


class InvalidTransformError(InvalidInputError):
    """A 4x4 matrix or quaternion is not a proper rigid transform / unit rotation."""

    code = "invalid_transform"


class InvalidPointsError(InvalidInputError):
    """The cloud array is malformed: wrong shape, NaN or Inf coordinates."""

    code = "invalid_points"


class TooFewPointsError(InvalidInputError):
    """The cloud has fewer points than the operation needs."""

    code = "too_few_points"


class DegenerateCloudError(InvalidInputError):
    """The cloud spans no volume (all points on a plane, a line or one spot)."""

    code = "degenerate_cloud"


class ObjectTooWideError(InvalidInputError):
    """No pair of opposite box faces fits inside the gripper's maximum opening."""

    code = "object_too_wide"


class NoObjectFoundError(InvalidInputError):
    """A scene crop (``segment=auto``) holds no object cluster of at least ``min_points`` points."""

    code = "no_object_found"


class InvalidMetricParamsError(InvalidInputError):
    """A parameter of the SOCP metric (mu, e_r, f_max, mass, ...) is out of range."""

    code = "invalid_metric_params"


class CloudFormatError(RequestError):
    """A point-cloud file is missing, unreadable or of an unsupported format."""

    code = "unreadable_cloud"


class SolverError(ScrewGraspError):
    """The conic solver failed in a way that is not an answer about the grasp."""

    code = "solver_error"


class UnauthorizedError(RequestError):
    """A bearer token is required and was missing or wrong."""

    code = "unauthorized"


class PayloadTooLargeError(RequestError):
    """The body or the cloud is larger than the service accepts."""

    code = "payload_too_large"


class UnsupportedMediaTypeError(RequestError):
    """The request's Content-Type is not one the route reads."""

    code = "unsupported_media_type"


class NotReadyError(ScrewGraspError):
    """The service is still loading its network; retry shortly."""

    code = "not_ready"


class RequestTimeoutError(ScrewGraspError):
    """The request took longer than the service's per-request limit."""

    code = "timeout"


class NotFoundError(RequestError):
    """The resource asked for does not exist; check the id."""

    code = "not_found"
