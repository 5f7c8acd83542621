"""FastAPI dependencies: settings, planner state, evaluation queue, the bearer token. Tests override them.

They are ``async def`` because none of them blocks: FastAPI runs a plain ``def`` dependency in
the thread pool, a thread hop each (four a plan, most of a millisecond under load), and calls an
``async def`` one inline on the event loop.
"""

from __future__ import annotations

from fastapi import Request

from service.auth import check_bearer
from service.http.metrics import ServiceMetrics
from service.settings import ServiceSettings
from service.state import ServiceState
from service.worker.queue import EvaluationQueue


async def get_settings(request: Request) -> ServiceSettings:
    """The app's settings."""
    settings: ServiceSettings = request.app.state.settings
    return settings


async def get_state(request: Request) -> ServiceState:
    """The planner state, once the network is loaded (503 ``not_ready`` before)."""
    state: ServiceState = request.app.state.service
    return state.require_ready()


async def get_metrics(request: Request) -> ServiceMetrics:
    """The app's metrics registry."""
    metrics: ServiceMetrics = request.app.state.metrics
    return metrics


async def get_evaluations(request: Request) -> EvaluationQueue:
    """The app's evaluation queue."""
    queue: EvaluationQueue = request.app.state.evaluations
    return queue


async def require_token(request: Request) -> None:
    """Check ``Authorization: Bearer <token>`` when a token is set (:func:`~service.auth.check_bearer`)."""
    check_bearer(
        request.app.state.settings, request.headers.get("authorization"), how="send 'Authorization: Bearer <token>'"
    )
