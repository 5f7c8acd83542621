"""How the service answers the project's errors: one table of HTTP statuses and gRPC codes.

The core's errors (:mod:`screwmetric.errors`) carry a stable ``code`` and know nothing of
transports; this is the one place where each class meets its HTTP status and its gRPC status
code (DESIGN.md section 9). A class not in the table takes its nearest listed base's row; an
error of no listed class (a fault of the service, the solver or a model) is a 500 / ``INTERNAL``.
"""

from __future__ import annotations

from typing import NamedTuple

from models.registry import ModelError
from screwmetric.errors import (
    CloudFormatError,
    InvalidInputError,
    NotFoundError,
    NotReadyError,
    PayloadTooLargeError,
    RequestError,
    RequestTimeoutError,
    ScrewGraspError,
    SolverError,
    UnauthorizedError,
    UnsupportedMediaTypeError,
)


class Status(NamedTuple):
    """An error's status on each transport: the HTTP status and the gRPC status code's name."""

    http: int
    grpc: str


#: Error class -> its statuses. Looked up along the class's MRO: a subclass takes its base's row.
STATUSES: dict[type[ScrewGraspError], Status] = {
    InvalidInputError: Status(422, "INVALID_ARGUMENT"),
    CloudFormatError: Status(400, "INVALID_ARGUMENT"),
    UnauthorizedError: Status(401, "UNAUTHENTICATED"),
    NotFoundError: Status(404, "NOT_FOUND"),
    PayloadTooLargeError: Status(413, "RESOURCE_EXHAUSTED"),
    UnsupportedMediaTypeError: Status(415, "INVALID_ARGUMENT"),
    RequestError: Status(400, "INVALID_ARGUMENT"),
    NotReadyError: Status(503, "UNAVAILABLE"),
    RequestTimeoutError: Status(504, "DEADLINE_EXCEEDED"),
    SolverError: Status(500, "INTERNAL"),
    ModelError: Status(500, "INTERNAL"),
}
#: What an error of no listed class answers.
INTERNAL = Status(500, "INTERNAL")


def status_of(exc: ScrewGraspError) -> Status:
    """The HTTP status and gRPC code of ``exc`` (its class's row, else its nearest listed base's)."""
    for cls in type(exc).__mro__:
        if cls in STATUSES:
            return STATUSES[cls]
    return INTERNAL
