"""Between the gRPC messages and the wire bodies: the generic codec, nothing written per field.

``wire_codec`` (generated with the stubs from ``proto/screwgrasp/v1/wire_codec.py``, the same file
the client gets) converts any ``screwgrasp.v1`` message to the JSON body of the HTTP API and back,
so a plan answered over gRPC carries exactly the body HTTP answers. The bodies then meet the
domain types through :mod:`service.convert`, the one converter, after the same pydantic
validation as HTTP's.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from screwmetric.errors import InvalidInputError, InvalidPointsError
from service.cloud_convert import points_from_bytes
from service.grpc.gen.screwgrasp.v1 import planner_pb2 as pb
from service.grpc.gen.screwgrasp.v1.wire_codec import body_to_message, message_to_body
from service.ros import cloud_from_cdr, with_cloud_header
from service.schemas import MetricRequest, PlanParams
from service.score_schemas import ScoreParams


def plan_params_from_proto(msg: pb.PlanRequest) -> PlanParams:
    """The validated plan parameters of a request (unset fields keep the HTTP defaults)."""
    data: dict[str, Any] = message_to_body(msg, drop_empty=True)
    data.pop("points", None)
    data.pop("pointcloud2", None)
    if "screws" not in data:
        data.setdefault("screw", {})
    return PlanParams.model_validate(data)


def plan_request_from_proto(msg: pb.PlanRequest) -> tuple[NDArray[np.float64], PlanParams]:
    """The points and validated parameters of a plan request.

    The points are ``points`` (packed float32 xyz) or ``pointcloud2`` (a CDR-serialised
    PointCloud2, whose header gives ``frame_id`` and ``stamp_ns``: :mod:`service.ros`), not both.

    Raises:
        InvalidPointsError: both given, or either malformed.
        InvalidInputError: ``format=ros``, which answers JSON messages (HTTP and the CLI).
    """
    params = plan_params_from_proto(msg)
    if params.format == "ros":
        raise InvalidInputError(
            "format=ros answers JSON messages: ask it over HTTP or the CLI; gRPC answers typed poses", field="format"
        )
    if not msg.pointcloud2:
        return points_from_bytes(msg.points), params
    if msg.points:
        raise InvalidPointsError("give points or pointcloud2, not both", field="points")
    cloud = cloud_from_cdr(msg.pointcloud2)
    return cloud.points, with_cloud_header(params, cloud)


def metric_request_from_proto(msg: pb.MetricRequest) -> MetricRequest:
    """The validated metric request of a gRPC one."""
    return MetricRequest.model_validate(message_to_body(msg, drop_empty=True))


def metric_response_to_proto(body: dict[str, Any]) -> pb.MetricResponse:
    """A metric body ``{"eta", "status", "forces"}`` as its gRPC message."""
    return body_to_message(body, pb.MetricResponse())


def plan_response_to_proto(body: dict[str, Any]) -> pb.PlanResponse:
    """A plan response body (:func:`service.convert.plan_result_to_body`) as its gRPC message.

    Its ``ros`` is not carried: gRPC refuses ``format=ros`` (the servicer), so it is always null here.
    """
    return body_to_message({k: v for k, v in body.items() if k != "ros"}, pb.PlanResponse())


def score_request_from_proto(msg: pb.ScoreRequest) -> tuple[NDArray[np.float64], ScoreParams]:
    """The points (packed float32 xyz) and validated parameters of a score request."""
    data: dict[str, Any] = message_to_body(msg, drop_empty=True)
    data.pop("points", None)
    if "screws" not in data:
        data.setdefault("screw", {})
    return points_from_bytes(msg.points), ScoreParams.model_validate(data)


def score_response_to_proto(body: dict[str, Any]) -> pb.ScoreResponse:
    """A score body (:func:`service.score_convert.score_result_to_body`) as its gRPC message.

    A candidate without contacts has empty ``contacts`` and ``normals``; a segment without an eta
    has NaN in ``segment_etas`` (repeated doubles hold no null).
    """
    candidates = []
    for c in body["candidates"]:
        if any(v is None for row in c["contacts"] for v in row):
            c = {**c, "contacts": [], "normals": []}
        candidates.append({**c, "segment_etas": [float("nan") if e is None else e for e in c["segment_etas"]]})
    return body_to_message({**body, "candidates": candidates}, pb.ScoreResponse())
