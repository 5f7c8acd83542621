"""The bearer token, checked the same way on every transport."""

from __future__ import annotations

import hmac

from screwmetric.errors import UnauthorizedError
from service.settings import ServiceSettings


def check_bearer(settings: ServiceSettings, authorization: str | None, *, how: str) -> None:
    """Accept ``authorization`` = ``Bearer <token>`` when ``SCREWGRASP_API_TOKEN`` is set (constant-time).

    Args:
        settings: The service settings (``api_token``; no check when it is unset).
        authorization: The ``Authorization`` header or metadata value, or ``None``.
        how: How the caller sends it, for the error message (``"send 'Authorization: Bearer <token>'"``).

    Raises:
        UnauthorizedError: a token is required and this one is missing or wrong.
    """
    if settings.api_token is None:
        return
    expected = settings.api_token.get_secret_value().encode()
    scheme, _, given = str(authorization or "").partition(" ")
    if scheme.lower() != "bearer" or not hmac.compare_digest(given.strip().encode(), expected):
        raise UnauthorizedError(f"a valid bearer token is required: {how}")
