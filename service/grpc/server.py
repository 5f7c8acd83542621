"""The gRPC server: ``screwgrasp.v1.GraspPlanner`` (Plan, Metric, Score), health and reflection.

It shares the HTTP service's :class:`~service.state.ServiceState` (one network per process), its
validation and its use cases (:mod:`service.usecases`): a request becomes the same pydantic wire
model through the generic codec, the use case answers the same body, and the codec makes it the
response message. The deadline is the service's limit or the caller's gRPC deadline, whichever
comes first. Errors take their gRPC codes from the service's one table (:mod:`service.errors`),
with the HTTP error body as JSON in the trailing metadata ``screwgrasp-error``.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from concurrent import futures
from typing import Any, TypeVar

import grpc
import orjson
import pydantic
from grpc_health.v1 import health, health_pb2, health_pb2_grpc
from grpc_reflection.v1alpha import reflection

from screwmetric.errors import InvalidInputError, ScrewGraspError
from service.auth import check_bearer
from service.errors import status_of
from service.grpc.convert import (
    metric_request_from_proto,
    metric_response_to_proto,
    plan_request_from_proto,
    plan_response_to_proto,
    score_request_from_proto,
    score_response_to_proto,
)
from service.grpc.gen.screwgrasp.v1 import planner_pb2 as pb
from service.grpc.gen.screwgrasp.v1 import planner_pb2_grpc as pb_grpc
from service.settings import ServiceSettings
from service.state import ServiceState
from service.usecases import deadline_for, metric_body, plan_body, score_body
from service.validation import error_from_validation

log = logging.getLogger("screwgrasp.grpc")
T = TypeVar("T")
SERVICE_NAME = "screwgrasp.v1.GraspPlanner"
ERROR_METADATA_KEY = "screwgrasp-error"


def grpc_code(exc: ScrewGraspError) -> grpc.StatusCode:
    """The gRPC status code of a project error (the service's one table, :mod:`service.errors`)."""
    code: grpc.StatusCode = getattr(grpc.StatusCode, status_of(exc).grpc)
    return code


class GraspPlannerServicer(pb_grpc.GraspPlannerServicer):
    """Plan, Metric and Score over gRPC: the same use cases as HTTP (:mod:`service.usecases`).

    Args:
        state: The shared planner state.
        settings: The service settings (token, limits).
    """

    def __init__(self, state: ServiceState, settings: ServiceSettings) -> None:
        self.state = state
        self.settings = settings

    def _guard(self, context: grpc.ServicerContext, work: Callable[[], T]) -> T:
        try:
            metadata = dict(context.invocation_metadata())
            check_bearer(self.settings, metadata.get("authorization"), how="metadata 'authorization: Bearer <token>'")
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
        context.set_trailing_metadata(((ERROR_METADATA_KEY, orjson.dumps({"error": exc.to_dict()}).decode()),))
        context.abort(grpc_code(exc), f"{exc.code}: {exc.message}")

    def Plan(self, request: pb.PlanRequest, context: grpc.ServicerContext) -> pb.PlanResponse:  # noqa: N802
        """Plan the region and poses (points as packed float32 xyz, or a serialised PointCloud2)."""

        def work() -> pb.PlanResponse:
            remaining = context.time_remaining()
            deadline = deadline_for(self.settings, remaining)
            points, params = plan_request_from_proto(request)
            with self.state.plan_slots.hold(deadline) as admitted:
                body, _ = plan_body(
                    self.state, self.settings, points, params, deadline=deadline, queued_ms=admitted.waited_ms
                )
            return plan_response_to_proto(body)

        return self._guard(context, work)

    def Score(self, request: pb.ScoreRequest, context: grpc.ServicerContext) -> pb.ScoreResponse:  # noqa: N802
        """Re-rank candidate grasps for the task (points as packed float32 xyz), in a plan slot."""

        def work() -> pb.ScoreResponse:
            deadline = deadline_for(self.settings, context.time_remaining())
            points, params = score_request_from_proto(request)
            with self.state.plan_slots.hold(deadline) as admitted:
                body, _ = score_body(
                    self.state, self.settings, points, params, deadline=deadline, queued_ms=admitted.waited_ms
                )
            return score_response_to_proto(body)

        return self._guard(context, work)

    def Metric(self, request: pb.MetricRequest, context: grpc.ServicerContext) -> pb.MetricResponse:  # noqa: N802
        """The SOCP metric of one contact pair."""
        return self._guard(context, lambda: metric_response_to_proto(metric_body(metric_request_from_proto(request))))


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
