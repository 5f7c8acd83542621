"""The converters of ``POST /v1/score``: its request to domain values, its result to the answer's body."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from screwmetric.errors import InvalidInputError, InvalidPointsError
from screwmetric.geometry.se3 import matrix_from_pose
from service.cloud_convert import cloud_to_domain
from service.convert import (
    CONVENTIONS,
    bounding_box_body,
    cloud_report_to_body,
    pose_frame_body,
    task_options,
    task_to_domain,
    wire,
)
from service.planner.grasp_conventions import ANYGRASP_DEFAULT_DEPTH, tcp_from_convention
from service.planner.rescore import ScoredGrasp, ScoreResult
from service.planner.task import Task
from service.planner.types import PlanOptions
from service.score_schemas import GraspIn, ScoreParams, ScoreRequest

Array = NDArray[np.float64]


def _grasp_matrix(grasp: GraspIn, index: int) -> Array:
    """One candidate's 4x4 in its own convention (``matrix``, or ``position`` + ``quaternion_xyzw``)."""
    if grasp.matrix is not None and grasp.position is None and grasp.quaternion_xyzw is None:
        return np.asarray(grasp.matrix, dtype=np.float64)
    if grasp.matrix is None and grasp.position is not None and grasp.quaternion_xyzw is not None:
        return matrix_from_pose(grasp.position, grasp.quaternion_xyzw)
    raise InvalidInputError(
        f"grasps[{index}] must give a matrix, or a position and a quaternion_xyzw (not both)", field="grasps"
    )


def score_params_to_domain(params: ScoreParams) -> tuple[Task, Array, Array | None, PlanOptions]:
    """The task, the candidates as ``T_request,tcp`` (K, 4, 4), their openings (K,) or ``None``, and the options.

    Raises:
        InvalidInputError: a candidate not a rigid transform (``field: grasps``), a depth on a
            convention that carries none (``field: depth``), or a bad task or option.
    """
    options = task_options(params)
    poses = np.stack([_grasp_matrix(g, i) for i, g in enumerate(params.grasps)])
    depths = [g.depth for g in params.grasps]
    depth = None
    if any(d is not None for d in depths):
        if params.convention != "anygrasp":
            raise InvalidInputError("grasps[].depth is anygrasp's (graspnetAPI's Grasp.depth); drop it", field="depth")
        depth = np.array([ANYGRASP_DEFAULT_DEPTH if d is None else d for d in depths])
    T_request_tcp = tcp_from_convention(poses, params.convention, options.gripper, depth=depth)
    widths = [g.width for g in params.grasps]
    openings = None
    if any(w is not None for w in widths):
        openings = np.array([options.gripper.max_opening if w is None else w for w in widths], dtype=np.float64)
    return task_to_domain(params), T_request_tcp, openings, options


def score_points(request: ScoreRequest) -> Array:
    """The request's cloud, (N, 3) metres: its ``points`` or its packed ``cloud`` (exactly one).

    Raises:
        InvalidPointsError: neither or both given, or a bad packed cloud.
    """
    if (request.points is None) == (request.cloud is None):
        raise InvalidPointsError("give the cloud as points or as cloud (packed float32), exactly one", field="points")
    if request.cloud is not None:
        return cloud_to_domain(request.cloud)
    return np.asarray(request.points, dtype=np.float64).reshape(-1, 3)


def _nullable(values: Array) -> list[list[float | None]]:
    """Rows of numbers with NaN as ``null`` (contacts of a candidate whose fingers met nothing)."""
    rounded: list[list[float]] = wire(values)
    return [[None if np.isnan(v) else v for v in row] for row in rounded]


def _candidate_body(c: ScoredGrasp) -> dict[str, Any]:
    return {
        "index": c.index,
        "rank": c.rank,
        "graspable": c.graspable,
        "reason": c.reason,
        "detail": c.detail,
        "eta": c.eta,
        "status": c.status,
        "score": None if c.score is None else wire(c.score),
        "segment_etas": list(c.segment_etas),
        "pose": pose_frame_body(c.matrix),
        "pregrasp": pose_frame_body(c.pregrasp_matrix),
        "opening": wire(c.opening),
        "width": wire(c.width),
        "contacts": _nullable(c.contacts),
        "normals": _nullable(c.normals),
    }


def score_result_to_body(result: ScoreResult, frame_id: str, convention: str, bbox_method: str) -> dict[str, Any]:
    """The answer of ``POST /v1/score`` (a :class:`~service.score_schemas.ScoreResponse`) as plain data."""
    return {
        "frame_id": frame_id,
        "conventions": CONVENTIONS,
        "convention": convention,
        "candidates": [_candidate_body(c) for c in result.candidates],
        "object_frame": pose_frame_body(result.object_frame),
        "bounding_box": bounding_box_body(result.box, bbox_method),
        "cloud": cloud_report_to_body(result.cloud),
        "gripper": result.gripper.to_dict(),
        "timing_ms": {stage: round(ms, 3) for stage, ms in result.timing_ms.items()},
    }
