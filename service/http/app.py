"""The HTTP service (FastAPI): ``create_app`` assembles settings, state, middleware and routes.

Routes are thin: they read the request, call the planner or the metric, and answer with orjson.
Dependencies (settings, state) live on ``app.state`` and are reached through
:mod:`service.http.deps`, so tests override them.
"""

from __future__ import annotations

import logging
import threading
import time
import uuid
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from starlette.responses import Response
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from screwmetric.errors import ScrewGraspError
from service.admission import PlanSlots
from service.http.logs import configure_json_logging
from service.http.metrics import ServiceMetrics
from service.http.responses import error_response, json_response
from service.http.routes import OPENAPI_COMPONENTS, router
from service.settings import ServiceSettings
from service.state import ServiceState
from service.validation import error_from_validation
from service.worker.queue import EvaluationQueue
from service.worker.store import EvaluationStore

log = logging.getLogger("screwgrasp.http")


class ObserveMiddleware:
    """Pure ASGI middleware: request id (``x-request-id`` in and out), metrics and a JSON log line.

    Written against ASGI directly rather than ``@app.middleware("http")``, which re-streams every
    request and response body through an extra task and costs milliseconds per plan.
    """

    def __init__(self, app: ASGIApp, metrics: ServiceMetrics) -> None:
        self.app = app
        self.metrics = metrics

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Time the request, tag it with its id, count it and log it."""
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = dict(scope.get("headers") or [])
        request_id = headers.get(b"x-request-id", b"").decode() or uuid.uuid4().hex
        scope.setdefault("state", {})["request_id"] = request_id
        start = time.perf_counter()
        status = 500

        async def send_wrapper(message: Message) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = int(message["status"])
                message.setdefault("headers", [])
                message["headers"] = [*message["headers"], (b"x-request-id", request_id.encode())]
            await send(message)

        try:
            await self.app(scope, receive, send_wrapper)
        finally:
            elapsed = time.perf_counter() - start
            route = getattr(scope.get("route"), "path", "unmatched")
            self.metrics.observe(route, scope["method"], status, elapsed)
            log.info(
                "request",
                extra={
                    "request_id": request_id,
                    "method": scope["method"],
                    "path": scope["path"],
                    "status": status,
                    "duration_ms": round(elapsed * 1e3, 3),
                },
            )


def create_app(
    settings: ServiceSettings | None = None,
    state: ServiceState | None = None,
    evaluations: EvaluationQueue | None = None,
) -> FastAPI:
    """Assemble the HTTP application.

    Args:
        settings: Configuration (read from ``SCREWGRASP_*`` when ``None``).
        state: Preloaded planner state (tests inject one); when ``None`` the network is loaded and
            warmed up in the background at start-up, and ``/readyz`` answers 503 until it is done.
        evaluations: The evaluation queue; by default one on ``settings.evaluations_db`` that runs
            on ``settings.dask_scheduler`` (or in-process). The app starts and closes it.
    """
    cfg = settings or ServiceSettings()
    configure_json_logging(cfg.log_level)
    service_state = state or ServiceState()
    service_state.plan_slots = PlanSlots(cfg.plan_concurrency)
    queue = evaluations or EvaluationQueue(
        EvaluationStore(cfg.evaluations_db),
        model=cfg.model,
        scheduler=cfg.dask_scheduler,
        threads=cfg.evaluation_threads,
    )

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        grpc_server = None
        if cfg.grpc_port:
            from service.grpc.server import build_grpc_server, mark_serving

            grpc_server = build_grpc_server(service_state, cfg, cfg.grpc_port)
            grpc_server.start()
            service_state.on_ready.append(lambda: mark_serving(grpc_server))
        queue.start()
        if not service_state.ready:
            threading.Thread(
                target=service_state.load, args=(cfg.model, cfg.torch_threads), name="model-loader", daemon=True
            ).start()
        try:
            yield
        finally:
            queue.close()
            if grpc_server is not None:
                grpc_server.stop(grace=1.0).wait()

    app = FastAPI(
        title="screwgrasp",
        version="0.1.0",
        description="Task-oriented grasp planning: ideal grasping region and ranked Panda poses for a task screw.",
        lifespan=lifespan,
    )
    app.state.settings = cfg
    app.state.service = service_state
    app.state.metrics = ServiceMetrics()
    app.state.evaluations = queue
    if cfg.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=cfg.cors_origins, allow_methods=["*"], allow_headers=["*"])

    app.add_middleware(ObserveMiddleware, metrics=app.state.metrics)

    @app.exception_handler(ScrewGraspError)
    async def project_error(request: Request, exc: ScrewGraspError) -> Response:
        return error_response(exc)

    @app.exception_handler(RequestValidationError)
    async def validation_error(request: Request, exc: RequestValidationError) -> Response:
        return error_response(error_from_validation(exc.errors()))

    @app.exception_handler(Exception)
    async def unexpected(request: Request, exc: Exception) -> Response:
        log.exception("unexpected error", extra={"request_id": getattr(request.state, "request_id", None)})
        body = {"code": "internal_error", "message": "an unexpected error; see the service log", "field": None}
        return json_response({"error": body}, 500)

    app.include_router(router)

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            from fastapi.openapi.utils import get_openapi

            schema = get_openapi(title=app.title, version=app.version, description=app.description, routes=app.routes)
            schema.setdefault("components", {}).setdefault("schemas", {}).update(OPENAPI_COMPONENTS)
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
    return app
