"""The project's error for a failed pydantic validation, the same on every path in."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import pydantic

from screwmetric.errors import InvalidInputError

#: Location parts that name where a value came from, not which field it is.
_SOURCES = ("body", "query")


def error_from_validation(
    exc: pydantic.ValidationError | Sequence[Any], *, document: str | None = None
) -> InvalidInputError:
    """An :class:`~screwmetric.errors.InvalidInputError` for the first error, naming its field.

    Args:
        exc: A pydantic ``ValidationError``, or the list of its errors (FastAPI's
            ``RequestValidationError.errors()``).
        document: What the caller calls the whole document (a trial file's name), put first.
    """
    errors = exc.errors() if isinstance(exc, pydantic.ValidationError) else list(exc)
    first = errors[0] if errors else {}
    field = ".".join(str(part) for part in first.get("loc", ()) if part not in _SOURCES) or None
    message = first.get("msg", "invalid value")
    if first.get("type", "") == "extra_forbidden":
        message = "unknown field; remove it (see the OpenAPI schema at /docs)"
    where = f"{field or 'request'}: {message}"
    return InvalidInputError(where if document is None else f"{document}: {where}", field=field)
