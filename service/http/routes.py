"""HTTP routes: thin wrappers that read the request, call the planner or the metric, answer JSON."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import Any, TypeVar

import pydantic
from fastapi import APIRouter, Depends, Request
from starlette.concurrency import run_in_threadpool
from starlette.responses import Response

from screwmetric.errors import PayloadTooLargeError, RequestTimeoutError, UnsupportedMediaTypeError
from service.http.bodies import PLAN_MEDIA_TYPES, media_type, parse_plan, read_body
from service.http.deps import get_evaluations, get_metrics, get_settings, get_state, require_token
from service.http.metrics import ServiceMetrics
from service.http.responses import json_response
from service.ros import POINTCLOUD2_MEDIA_TYPE
from service.schemas import MetricRequest, MetricResponse, PlanRequest, PlanResponse
from service.score_convert import score_points
from service.score_schemas import ScoreRequest, ScoreResponse
from service.settings import ServiceSettings
from service.state import ServiceState
from service.usecases import deadline_for, metric_body, plan_body, score_body
from service.validation import error_from_validation
from service.worker.convert import evaluation_to_body
from service.worker.queue import EvaluationQueue
from service.worker.schemas import EvaluationOut, EvaluationRequest

router = APIRouter()
T = TypeVar("T")

_ERROR = {"description": 'Bad request: `{"error": {"code", "message", "field"}}`'}
_ERRORS: dict[int | str, dict[str, Any]] = {code: _ERROR for code in (401, 413, 415, 422, 503, 504)}


async def _run(settings: ServiceSettings, fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """Run blocking work in the thread pool under the per-request timeout (504 past it).

    A plan also stops itself at its deadline (:func:`~service.usecases.deadline_for`), so the
    worker thread is free again; this wait is the backstop for a single stage that overruns.
    """
    try:
        return await asyncio.wait_for(run_in_threadpool(fn, *args, **kwargs), timeout=settings.request_timeout_s)
    except TimeoutError as exc:
        raise RequestTimeoutError(
            f"the request took longer than {settings.request_timeout_s} s; send a smaller cloud or a coarser grid"
        ) from exc


M = TypeVar("M", bound=pydantic.BaseModel)


async def _read_json(request: Request, settings: ServiceSettings, model: type[M], route: str) -> M:
    """The validated JSON body of ``route`` (415 for another media type, 413 past the size limit, 422 invalid)."""
    if media_type(request) != "application/json":
        raise UnsupportedMediaTypeError(f"{route} takes application/json", field="body")
    body = await read_body(request, settings.max_body_bytes)
    try:
        return model.model_validate_json(body)
    except pydantic.ValidationError as exc:
        raise error_from_validation(exc) from exc


def _json(payload: Any) -> Response:
    return json_response(payload)


#: Schemas referenced by the hand-written request bodies, merged into the OpenAPI components.
OPENAPI_COMPONENTS: dict[str, Any] = {}


def _schema(model: type[pydantic.BaseModel]) -> dict[str, Any]:
    """``model``'s JSON schema with its definitions hoisted into the OpenAPI components."""
    schema = model.model_json_schema(ref_template="#/components/schemas/{model}")
    OPENAPI_COMPONENTS.update(schema.pop("$defs", {}))
    OPENAPI_COMPONENTS[model.__name__] = schema
    return {"$ref": f"#/components/schemas/{model.__name__}"}


_QUERY_DOC = (
    "For application/octet-stream (float32 little-endian x, y, z), application/x-npy and "
    "application/x-ros2-pointcloud2 (one CDR-serialised sensor_msgs/msg/PointCloud2: its header gives frame_id "
    "and stamp_ns) bodies the parameters are query parameters: screw_axis and screw_point (or screw_l and "
    "screw_m) as 'x,y,z', up and object_hint as 'x,y,z', env_contact 'px,py,pz,nx,ny,nz' (repeatable), frame_id, "
    "stamp_ns, format, cloud_filter, segment, bbox_method, grid_pitch, threshold, max_poses, scorer, heuristic, "
    "certify, rerank, include ('grid,region_points,point_scores', or the key repeated); gripper, load and "
    "contact as JSON objects, screws as a JSON list."
)


@router.post(
    "/v1/plan",
    response_model=PlanResponse,
    responses=_ERRORS,
    summary="Plan the grasping region and ranked poses for a task screw",
    description=_QUERY_DOC,
    dependencies=[Depends(require_token)],
    openapi_extra={
        "requestBody": {
            "required": True,
            "content": {
                "application/json": {"schema": _schema(PlanRequest)},
                "application/octet-stream": {"schema": {"type": "string", "format": "binary"}},
                "application/x-npy": {"schema": {"type": "string", "format": "binary"}},
                POINTCLOUD2_MEDIA_TYPE: {"schema": {"type": "string", "format": "binary"}},
            },
        }
    },
)
async def plan_route(
    request: Request,
    settings: ServiceSettings = Depends(get_settings),
    state: ServiceState = Depends(get_state),
    metrics: ServiceMetrics = Depends(get_metrics),
) -> Response:
    """``POST /v1/plan``: JSON, binary float32 xyz or ``.npy`` body."""
    body = await read_body(request, settings.max_body_bytes)
    points, params = parse_plan(body, media_type(request), request.query_params.multi_items(), settings.max_points)
    deadline = deadline_for(settings)
    async with state.plan_slots.hold_async(deadline) as admitted:  # waits on the loop, in turn
        answer, timing = await _run(
            settings, plan_body, state, settings, points, params, deadline=deadline, queued_ms=admitted.waited_ms
        )
    metrics.observe_stages(timing)
    return _json(answer)


@router.post(
    "/v1/score",
    response_model=ScoreResponse,
    responses=_ERRORS,
    summary="Re-rank candidate grasps of any generator by the task's SOCP, contacts found on the cloud",
    dependencies=[Depends(require_token)],
    openapi_extra={
        "requestBody": {"required": True, "content": {"application/json": {"schema": _schema(ScoreRequest)}}}
    },
)
async def score_route(
    request: Request,
    settings: ServiceSettings = Depends(get_settings),
    state: ServiceState = Depends(get_state),
) -> Response:
    """``POST /v1/score``: a JSON :class:`~service.score_schemas.ScoreRequest` (``points`` or packed ``cloud``)."""
    parsed = await _read_json(request, settings, ScoreRequest, "POST /v1/score")
    points = score_points(parsed)
    parsed.points = None  # drop the 10^4 Python lists now
    deadline = deadline_for(settings)
    async with state.plan_slots.hold_async(deadline) as admitted:  # a score is CPU work as a plan is
        answer, _ = await _run(
            settings, score_body, state, settings, points, parsed, deadline=deadline, queued_ms=admitted.waited_ms
        )
    return _json(answer)


@router.post(
    "/v1/metric",
    response_model=MetricResponse,
    responses=_ERRORS,
    summary="The task-dependent grasp metric (SOCP) of one contact pair",
    dependencies=[Depends(require_token)],
    openapi_extra={
        "requestBody": {"required": True, "content": {"application/json": {"schema": _schema(MetricRequest)}}}
    },
)
async def metric_route(request: Request, settings: ServiceSettings = Depends(get_settings)) -> Response:
    """``POST /v1/metric``: a JSON :class:`~service.schemas.MetricRequest`."""
    parsed = await _read_json(request, settings, MetricRequest, "POST /v1/metric")
    return _json(await _run(settings, metric_body, parsed))


@router.post(
    "/v1/evaluations",
    status_code=202,
    response_model=EvaluationOut,
    responses=_ERRORS,
    summary="Queue a trial for the FGE worker; the answer's id is polled with GET",
    dependencies=[Depends(require_token)],
    openapi_extra={
        "requestBody": {"required": True, "content": {"application/json": {"schema": _schema(EvaluationRequest)}}}
    },
)
async def create_evaluation_route(
    request: Request,
    settings: ServiceSettings = Depends(get_settings),
    queue: EvaluationQueue = Depends(get_evaluations),
) -> Response:
    """``POST /v1/evaluations``: a JSON :class:`~service.worker.schemas.EvaluationRequest`; 202, the evaluation."""
    parsed = await _read_json(request, settings, EvaluationRequest, "POST /v1/evaluations")
    if parsed.trial.cloud.count > settings.max_points:
        raise PayloadTooLargeError(
            f"the trial has {parsed.trial.cloud.count} points; the limit is {settings.max_points}", field="trial.cloud"
        )
    evaluation = await run_in_threadpool(queue.submit, parsed)
    return json_response(evaluation_to_body(evaluation), 202)


@router.get(
    "/v1/evaluations/{evaluation_id}",
    response_model=EvaluationOut,
    responses={404: _ERROR, 401: _ERROR},
    summary="Status of an evaluation, and its FGE once done",
    dependencies=[Depends(require_token)],
)
async def get_evaluation_route(evaluation_id: str, queue: EvaluationQueue = Depends(get_evaluations)) -> Response:
    """``GET /v1/evaluations/{id}``: ``queued``, ``running``, ``done`` (with the FGE) or ``failed`` (with the error)."""
    evaluation = await run_in_threadpool(queue.store.get, evaluation_id)
    return _json(evaluation_to_body(evaluation))


@router.get("/v1/model", summary="The loaded network's model card", dependencies=[Depends(require_token)])
async def model_route(state: ServiceState = Depends(get_state)) -> Response:
    """``GET /v1/model``: the card of the weights the planner uses."""
    return _json(state.card)


@router.get("/healthz", summary="Liveness: the process answers")
async def healthz() -> Response:
    """Always ``{"status": "ok"}`` while the process runs."""
    return _json({"status": "ok"})


@router.get("/readyz", summary="Readiness: the network is loaded and warmed up")
async def readyz(request: Request) -> Response:
    """200 once the network is loaded and warmed up, 503 before."""
    state: ServiceState = request.app.state.service
    body = {"ready": state.ready, "model": state.card.get("name")}
    return json_response(body, 200 if state.ready else 503)


@router.get("/metrics", summary="Prometheus metrics")
async def metrics_route(metrics: ServiceMetrics = Depends(get_metrics)) -> Response:
    """Request counts and latency histograms by route and status, and planner stage timings."""
    return Response(metrics.exposition(), media_type="text/plain; version=0.0.4")


__all__ = ["PLAN_MEDIA_TYPES", "router"]
