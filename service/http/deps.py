"""FastAPI dependencies: settings, planner state, evaluation queue, the bearer token. Tests override them."""

from __future__ import annotations

import hmac

from fastapi import Request

from screwmetric.errors import NotReadyError, UnauthorizedError
from service.http.metrics import ServiceMetrics
from service.settings import ServiceSettings
from service.state import ServiceState
from service.worker.queue import EvaluationQueue


def get_settings(request: Request) -> ServiceSettings:
    """The app's settings."""
    settings: ServiceSettings = request.app.state.settings
    return settings


def get_state(request: Request) -> ServiceState:
    """The planner state, once the network is loaded (503 ``not_ready`` before)."""
    state: ServiceState = request.app.state.service
    if not state.ready:
        raise NotReadyError("the service is still loading its network; retry in a moment (see /readyz)")
    return state


def get_metrics(request: Request) -> ServiceMetrics:
    """The app's metrics registry."""
    metrics: ServiceMetrics = request.app.state.metrics
    return metrics


def get_evaluations(request: Request) -> EvaluationQueue:
    """The app's evaluation queue."""
    queue: EvaluationQueue = request.app.state.evaluations
    return queue


def require_token(request: Request) -> None:
    """Check ``Authorization: Bearer <token>`` when ``SCREWGRASP_API_TOKEN`` is set (constant-time)."""
    settings: ServiceSettings = request.app.state.settings
    if settings.api_token is None:
        return
    expected = settings.api_token.get_secret_value().encode()
    header = request.headers.get("authorization", "")
    scheme, _, given = header.partition(" ")
    if scheme.lower() != "bearer" or not hmac.compare_digest(given.strip().encode(), expected):
        raise UnauthorizedError("a valid bearer token is required: send 'Authorization: Bearer <token>'")
