"""The service's operations, one use case each, shared by every transport (HTTP, gRPC).

A transport reads its request into validated wire parameters (:mod:`service.schemas`), calls the
use case, and writes the body it returns: HTTP as JSON, gRPC through the generic codec. So both
plan with the same readiness check, the same limits, the same deadline and the same body.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from screwmetric.errors import PayloadTooLargeError
from screwmetric.socp import solve_fast, solve_reference
from service.convert import metric_request_to_domain, metric_result_to_wire, plan_params_to_domain, plan_result_to_body
from service.planner.pipeline import plan_task
from service.planner.rescore import score_grasps
from service.ros import ros_answer
from service.schemas import MetricRequest, PlanParams
from service.score_convert import score_params_to_domain, score_result_to_body
from service.score_schemas import ScoreParams
from service.settings import ServiceSettings
from service.state import ServiceState


def deadline_for(settings: ServiceSettings, remaining_s: float | None = None) -> float:
    """The ``time.monotonic()`` deadline of a request: the service's limit, or the caller's if sooner.

    Args:
        settings: ``request_timeout_s`` is the service's limit.
        remaining_s: Seconds the caller still waits (a gRPC deadline), or ``None``.
    """
    limit = settings.request_timeout_s if remaining_s is None else min(settings.request_timeout_s, remaining_s)
    return time.monotonic() + limit


def plan_body(
    state: ServiceState,
    settings: ServiceSettings,
    points: NDArray[np.float64],
    params: PlanParams,
    *,
    deadline: float,
    queued_ms: float = 0.0,
) -> tuple[dict[str, Any], dict[str, float]]:
    """Plan: the response body (:class:`~service.schemas.PlanResponse` as plain data) and the stage timings.

    The transport calls it holding one of the process's plan slots (``state.plan_slots``,
    :class:`~service.admission.PlanSlots`); ``queued_ms``, how long it waited for the slot, is
    the answer's ``timing_ms.queue``.

    Raises:
        NotReadyError: the network is still loading.
        PayloadTooLargeError: more than ``settings.max_points`` points.
        RequestTimeoutError: the plan ran past ``deadline`` (it stops at the end of a stage).
        ScrewGraspError: any of the planner's errors about the request.
    """
    ready = state.require_ready()
    _check_size(points, settings)
    task, options = plan_params_to_domain(params)
    scorer = ready.scorer if options.scorer == "network" else None
    planned = plan_task(points, task, options, scorer=scorer, deadline=deadline)
    result = replace(planned, timing_ms={"queue": queued_ms, **planned.timing_ms})
    body = plan_result_to_body(result, params.frame_id, params.bbox_method, params.include)
    if params.format == "ros":
        body["ros"] = ros_answer(body, params.stamp_ns)
    return body, result.timing_ms


def score_body(
    state: ServiceState,
    settings: ServiceSettings,
    points: NDArray[np.float64],
    params: ScoreParams,
    *,
    deadline: float,
    queued_ms: float = 0.0,
) -> tuple[dict[str, Any], dict[str, float]]:
    """Score candidate grasps: the :class:`~service.score_schemas.ScoreResponse` body and the stage timings.

    Held in a plan slot like a plan (the same CPU), with the same limits and deadline; the
    network is not used, but a service still loading answers ``not_ready`` for every request alike.

    Raises:
        NotReadyError, PayloadTooLargeError, RequestTimeoutError, ScrewGraspError: as :func:`plan_body`.
    """
    state.require_ready()
    _check_size(points, settings)
    task, T_request_tcp, openings, options = score_params_to_domain(params)
    scored = score_grasps(points, task, T_request_tcp, options, openings=openings, deadline=deadline)
    timing = {"queue": queued_ms, **scored.timing_ms}
    body = score_result_to_body(
        replace(scored, timing_ms=timing), params.frame_id, params.convention, params.bbox_method
    )
    return body, timing


def _check_size(points: NDArray[np.float64], settings: ServiceSettings) -> None:
    if points.shape[0] > settings.max_points:
        raise PayloadTooLargeError(
            f"{points.shape[0]} points is over the limit of {settings.max_points}; downsample the cloud",
            field="points",
        )


def metric_body(request: MetricRequest) -> dict[str, Any]:
    """The SOCP metric of one contact pair: the :class:`~service.schemas.MetricResponse` body."""
    instance, params = metric_request_to_domain(request)
    solve = solve_reference if request.solver == "reference" else solve_fast
    return metric_result_to_wire(solve(instance, params)).model_dump(mode="json")
