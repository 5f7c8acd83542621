"""The gRPC server: ``screwgrasp.v1.GraspPlanner`` (Plan, Metric), health and reflection.

It shares the HTTP service's :class:`~service.state.ServiceState` (one network per process) and
its validation: requests become the same pydantic wire models, then the same domain types.
Errors map to gRPC codes (``INVALID_ARGUMENT`` for bad input, ``UNAUTHENTICATED``,
``RESOURCE_EXHAUSTED`` for oversized requests, ``UNAVAILABLE`` while loading, ``DEADLINE_EXCEEDED``,
``INTERNAL``) with the HTTP error body as JSON in the trailing metadata ``screwgrasp-error``.
"""

from __future__ import annotations

import hmac
import logging
from collections.abc import Callable
from concurrent import futures
from typing import Any, TypeVar

import grpc
import orjson
import pydantic
from grpc_health.v1 import health, health_pb2, health_pb2_grpc
from grpc_reflection.v1alpha import reflection

from screwmetric.errors import (
    InvalidInputError,
    NotReadyError,
    PayloadTooLargeError,
    ScrewGraspError,
    UnauthorizedError,
)
from screwmetric.socp import solve_fast, solve_reference
from service.convert import (
    error_from_validation,
    metric_request_to_domain,
    plan_params_to_domain,
    plan_result_to_body,
    points_from_bytes,
)
from service.grpc.convert import (
    metric_request_from_proto,
    metric_response_to_proto,
    plan_params_from_proto,
    plan_response_to_proto,
    validate_plan_params,
)
from service.grpc.gen.screwgrasp.v1 import planner_pb2 as pb
from service.grpc.gen.screwgrasp.v1 import planner_pb2_grpc as pb_grpc
from service.planner.pipeline import plan
from service.settings import ServiceSettings
from service.state import ServiceState

log = logging.getLogger("screwgrasp.grpc")
T = TypeVar("T")
SERVICE_NAME = "screwgrasp.v1.GraspPlanner"
ERROR_METADATA_KEY = "screwgrasp-error"

#: HTTP status of a project error -> gRPC status code.
GRPC_CODES = {
    400: grpc.StatusCode.INVALID_ARGUMENT,
    401: grpc.StatusCode.UNAUTHENTICATED,
    413: grpc.StatusCode.RESOURCE_EXHAUSTED,
    415: grpc.StatusCode.INVALID_ARGUMENT,
    422: grpc.StatusCode.INVALID_ARGUMENT,
    503: grpc.StatusCode.UNAVAILABLE,
    504: grpc.StatusCode.DEADLINE_EXCEEDED,
    500: grpc.StatusCode.INTERNAL,
}


class GraspPlannerServicer(pb_grpc.GraspPlannerServicer):
    """Plan and Metric over gRPC.

    Args:
        state: The shared planner state.
        settings: The service settings (token, limits).
    """

    def __init__(self, state: ServiceState, settings: ServiceSettings) -> None:
        self.state = state
        self.settings = settings

    def _guard(self, context: grpc.ServicerContext, work: Callable[[], T]) -> T:
        try:
            self._check_token(context)
            return work()
        except pydantic.ValidationError as exc:
            self._abort(context, error_from_validation(exc))
        except ScrewGraspError as exc:
            self._abort(context, exc)
        except Exception:
            log.exception("unexpected error")
            self._abort(context, ScrewGraspError("an unexpected error; see the service log", code="internal_error"))
        raise AssertionError("unreachable")  # context.abort raises

    def _abort(self, context: grpc.ServicerContext, exc: ScrewGraspError) -> None:
        status = exc.http_status if exc.http_status in GRPC_CODES else 500
        context.set_trailing_metadata(((ERROR_METADATA_KEY, orjson.dumps({"error": exc.to_dict()}).decode()),))
        context.abort(GRPC_CODES[status], f"{exc.code}: {exc.message}")

    def _check_token(self, context: grpc.ServicerContext) -> None:
        if self.settings.api_token is None:
            return
        expected = self.settings.api_token.get_secret_value().encode()
        header = dict(context.invocation_metadata()).get("authorization", "")
        scheme, _, given = str(header).partition(" ")
        if scheme.lower() != "bearer" or not hmac.compare_digest(given.strip().encode(), expected):
            raise UnauthorizedError("a valid bearer token is required: metadata 'authorization: Bearer <token>'")

    def _ready(self) -> ServiceState:
        if not self.state.ready:
            raise NotReadyError("the service is still loading its network; retry in a moment")
        return self.state

    def Plan(self, request: pb.PlanRequest, context: grpc.ServicerContext) -> pb.PlanResponse:  # noqa: N802
        """Plan the region and poses (points as packed float32 xyz)."""

        def work() -> pb.PlanResponse:
            state = self._ready()
            points = points_from_bytes(request.points)
            if points.shape[0] > self.settings.max_points:
                raise PayloadTooLargeError(
                    f"{points.shape[0]} points is over the limit of {self.settings.max_points}", field="points"
                )
            params = validate_plan_params(plan_params_from_proto(request))
            screw, options = plan_params_to_domain(params)
            scorer = state.scorer if options.scorer == "network" else None
            result = plan(points, screw, options, scorer=scorer)
            return plan_response_to_proto(plan_result_to_body(result, params.frame_id, params.bbox_method))

        return self._guard(context, work)

    def Metric(self, request: pb.MetricRequest, context: grpc.ServicerContext) -> pb.MetricResponse:  # noqa: N802
        """The SOCP metric of one contact pair."""

        def work() -> pb.MetricResponse:
            body = metric_request_from_proto(request)
            instance, params = metric_request_to_domain(body)
            solve = solve_reference if body.solver == "reference" else solve_fast
            return metric_response_to_proto(solve(instance, params).to_dict())

        return self._guard(context, work)


def build_grpc_server(state: ServiceState, settings: ServiceSettings, port: int, *, threads: int = 8) -> grpc.Server:
    """A started-able gRPC server on ``settings.host:port`` with health and reflection.

    Message size limits follow ``max_body_bytes``; the health status of the planner service is
    SERVING once the network is ready (:func:`mark_serving`).
    """
    limit = settings.max_body_bytes
    options: list[tuple[str, Any]] = [
        ("grpc.max_receive_message_length", limit),
        ("grpc.max_send_message_length", limit),
    ]
    server = grpc.server(futures.ThreadPoolExecutor(max_workers=threads), options=options)
    pb_grpc.add_GraspPlannerServicer_to_server(  # type: ignore[no-untyped-call]
        GraspPlannerServicer(state, settings), server
    )
    health_servicer = health.HealthServicer()
    health_pb2_grpc.add_HealthServicer_to_server(health_servicer, server)
    status = health_pb2.HealthCheckResponse.SERVING if state.ready else health_pb2.HealthCheckResponse.NOT_SERVING
    for name in ("", SERVICE_NAME):
        health_servicer.set(name, status)
    server.health_servicer = health_servicer
    names = (
        pb.DESCRIPTOR.services_by_name["GraspPlanner"].full_name,
        health_pb2.DESCRIPTOR.services_by_name["Health"].full_name,
        reflection.SERVICE_NAME,
    )
    reflection.enable_server_reflection(names, server)
    if server.add_insecure_port(f"{settings.host}:{port}") == 0:
        raise InvalidInputError(f"cannot bind the gRPC port {settings.host}:{port}", field="grpc_port")
    return server


def mark_serving(server: grpc.Server) -> None:
    """Set the health status of every service to SERVING."""
    health_servicer = server.health_servicer
    for name in ("", SERVICE_NAME):
        health_servicer.set(name, health_pb2.HealthCheckResponse.SERVING)
