"""Responses: orjson bodies and the error body of DESIGN.md section 9."""

from __future__ import annotations

from typing import Any

import orjson
from starlette.responses import Response

from screwmetric.errors import ScrewGraspError
from service.errors import status_of


def json_response(payload: Any, status_code: int = 200, headers: dict[str, str] | None = None) -> Response:
    """An ``application/json`` response serialised by orjson (numpy arrays allowed)."""
    return Response(
        orjson.dumps(payload, option=orjson.OPT_SERIALIZE_NUMPY),
        status_code=status_code,
        media_type="application/json",
        headers=headers,
    )


def error_response(exc: ScrewGraspError) -> Response:
    """``{"error": {"code", "message", "field"}}`` with the error's HTTP status."""
    status = status_of(exc).http
    headers = {"WWW-Authenticate": "Bearer"} if status == 401 else None
    return json_response({"error": exc.to_dict()}, status, headers)
