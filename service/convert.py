"""The one converter between wire schemas (:mod:`service.schemas`) and domain types."""

from __future__ import annotations

import base64
import binascii
from typing import Any

import numpy as np
from numpy.typing import NDArray

from screwmetric.errors import InvalidPointsError, InvalidScrewError
from screwmetric.geometry.conditioning import CloudReport
from screwmetric.geometry.pivot import EnvContact
from screwmetric.geometry.screw import Screw, screw_from_axis_point, screw_from_plucker
from screwmetric.geometry.se3 import pose_from_matrix
from screwmetric.socp.problem import GraspInstance, MetricParams, make_instance
from screwmetric.socp.result import MetricResult
from service.planner.gripper import Gripper
from service.planner.types import GridCells, PlanOptions, PlanResult
from service.schemas import (
    CloudIn,
    MetricRequest,
    MetricResponse,
    PlanParams,
    PlanResponse,
    ScrewIn,
)


def metric_request_to_domain(request: MetricRequest) -> tuple[GraspInstance, MetricParams]:
    """Validate a metric request into a grasp instance and its parameters.

    Raises:
        InvalidInputError, InvalidScrewError, InvalidMetricParamsError: a value is out of range.
    """
    instance = make_instance(
        request.c1,
        request.n1,
        request.c2,
        request.n2,
        request.l,
        [e.point for e in request.env] or None,
        [e.normal for e in request.env] or None,
    )
    params = MetricParams(
        mu=request.mu,
        mu_env=request.mu_env,
        e_r=request.e_r,
        f_max=request.f_max,
        mass=request.mass,
        gravity=(request.gravity[0], request.gravity[1], request.gravity[2]),
        com=(request.com[0], request.com[1], request.com[2]),
    )
    return instance, params


def metric_result_to_wire(result: MetricResult) -> MetricResponse:
    """The wire form of a metric result."""
    return MetricResponse.model_validate(result.to_dict())


def points_from_bytes(data: bytes) -> NDArray[np.float64]:
    """Packed little-endian float32 x, y, z triples as an (N, 3) float64 array (no per-point objects)."""
    if len(data) % 12:
        raise InvalidPointsError(
            f"points are float32 x, y, z triples (12 bytes a point); {len(data)} bytes is not a multiple of 12",
            field="points",
        )
    return np.frombuffer(data, dtype="<f4").reshape(-1, 3).astype(np.float64)


def screw_to_domain(screw: ScrewIn) -> Screw:
    """The validated screw of ``{axis, point}`` or ``{l, m}``.

    Raises:
        InvalidScrewError: neither or both forms given, or the line is invalid.
    """
    given = {name for name in ("axis", "point", "l", "m") if getattr(screw, name) is not None}
    if given == {"axis", "point"} and screw.axis is not None and screw.point is not None:
        return screw_from_axis_point(screw.axis, screw.point)
    if given == {"l", "m"} and screw.l is not None and screw.m is not None:
        return screw_from_plucker(screw.l, screw.m)
    raise InvalidScrewError(
        f"give the screw as {{axis, point}} or as {{l, m}}; got {sorted(given) or 'nothing'}", field="screw"
    )


def plan_params_to_domain(params: PlanParams) -> tuple[Screw, PlanOptions]:
    """The screw and planner options of a plan request (everything but the points)."""
    screw = screw_to_domain(params.screw)
    options = PlanOptions(
        up=(params.up[0], params.up[1], params.up[2]),
        cloud_filter=params.cloud_filter,
        segment=params.segment,
        object_hint=None
        if params.object_hint is None
        else (params.object_hint[0], params.object_hint[1], params.object_hint[2]),
        bbox_method=params.bbox_method,
        grid_pitch=params.grid_pitch,
        threshold=params.threshold,
        max_poses=params.max_poses,
        gripper=Gripper(**params.gripper.model_dump()),
        scorer=params.scorer,
        heuristic=params.heuristic,
        certify=params.certify,
        rerank=params.rerank,
        include_grid=params.include_grid,
        env_contacts=tuple(
            EnvContact((e.point[0], e.point[1], e.point[2]), (e.normal[0], e.normal[1], e.normal[2]))
            for e in params.env_contacts
        ),
    )
    return screw, options


def _frame(matrix: np.ndarray) -> dict[str, list[float] | list[list[float]]]:
    pose = pose_from_matrix(matrix, validate=False)  # built by the planner as rigid transforms
    return {
        "position": pose.position.tolist(),
        "quaternion_xyzw": pose.quaternion_xyzw.tolist(),
        "matrix": matrix.tolist(),
    }


def _metric_body(result: MetricResult) -> dict[str, Any]:
    return result.to_dict()


def cloud_report_to_body(report: CloudReport) -> dict[str, Any]:
    """The ``cloud`` of a plan response (a :class:`~service.schemas.CloudReportOut`) as plain data."""
    plane = report.support_plane
    return {
        "received": int(report.received),
        "kept": int(report.kept),
        "outliers": int(report.outliers),
        "support": int(report.support),
        "other": int(report.other),
        "clusters": int(report.clusters),
        "cloud_filter": report.cloud_filter,
        "segment": report.segment,
        "estimator": report.estimator,
        "noise_m": None if report.noise is None else float(report.noise),
        "support_plane": None
        if plane is None
        else {
            "normal": np.asarray(plane.normal, dtype=np.float64).tolist(),
            "offset": float(plane.offset),
            "points": int(plane.points),
        },
    }


def _grid_to_body(grid: GridCells) -> list[dict[str, Any]]:
    columns = zip(grid.faces.tolist(), grid.ci.tolist(), grid.cj.tolist(), grid.score.tolist(), strict=True)
    return [
        {"faces": faces, "ci": ci, "cj": cj, "score": score, "occupied": occupied, "center": center}
        for (faces, ci, cj, score), occupied, center in zip(
            columns, grid.occupied.tolist(), grid.center.tolist(), strict=True
        )
    ]


def plan_result_to_body(result: PlanResult, frame_id: str, bbox_method: str = "gravity") -> dict[str, Any]:
    """The response body of a plan (DESIGN.md section 8) as plain JSON data, request frame.

    It has exactly the fields of :class:`~service.schemas.PlanResponse` (a test validates it) but is
    built without pydantic, since it sits on the hot path of every request.
    """
    box = result.bounding_box
    poses = []
    for p in result.poses:
        pose = pose_from_matrix(p.matrix, validate=False)
        pre = pose_from_matrix(p.pregrasp_matrix, validate=False)
        poses.append(
            {
                "rank": p.rank,
                "score": p.score,
                "position": pose.position.tolist(),
                "quaternion_xyzw": pose.quaternion_xyzw.tolist(),
                "matrix": p.matrix.tolist(),
                "pregrasp_position": pre.position.tolist(),
                "pregrasp_quaternion_xyzw": pre.quaternion_xyzw.tolist(),
                "approach": p.approach.tolist(),
                "closing": p.closing.tolist(),
                "width": p.width,
                "contacts": p.contacts.tolist(),
                "approach_face": p.approach_face,
                "faces": p.faces,
                "certificate": None if p.certificate is None else _metric_body(p.certificate),
                "eta": p.eta,
            }
        )
    return {
        "frame_id": frame_id,
        "conventions": CONVENTIONS,
        "object_frame": _frame(result.object_frame),
        "bounding_box": {
            "method": bbox_method,
            "center": box.center.tolist(),
            "rotation": box.rotation.tolist(),
            "extents": box.extents.tolist(),
        },
        "contact_faces": [
            {
                "index": f.index,
                "normal": f.frame.rotation[:, 1].tolist(),
                "width": f.width,
                "grid_shape": list(f.grid_shape),
                "object_frame": _frame(f.frame.transform()),
            }
            for f in result.contact_faces
        ],
        "grid": _grid_to_body(result.grid),
        "region": {"indices": result.region_indices.tolist(), "scores": result.region_scores.tolist()},
        "cloud": cloud_report_to_body(result.cloud),
        "poses": poses,
        "gripper": result.gripper.to_dict(),
        "scorer": result.scorer,
        "scorer_reason": result.scorer_reason,
        "model": result.model,
        "timing_ms": result.timing_ms,
    }


def plan_result_to_wire(result: PlanResult, frame_id: str, bbox_method: str = "gravity") -> PlanResponse:
    """The response body as the validated :class:`~service.schemas.PlanResponse` model."""
    return PlanResponse.model_validate(plan_result_to_body(result, frame_id, bbox_method))


#: Conventions repeated in every plan response (DESIGN.md section 3).
CONVENTIONS = {
    "units": "metres, newtons, seconds, kilograms",
    "frames": "right-handed; T = [[R, p], [0, 1]] maps TCP coordinates to the request frame",
    "quaternion": "xyzw",
    "tcp": "z = approach (into the object), y = closing direction, x = y x z; origin midway between the fingertips",
}


def cloud_to_wire(points: NDArray[np.floating[Any]]) -> CloudIn:
    """A cloud as the packed base64 float32 form of trial files.

    Args:
        points: Shape (N, 3), metres.
    """
    arr = np.ascontiguousarray(np.asarray(points, dtype="<f4").reshape(-1, 3))
    return CloudIn(count=int(arr.shape[0]), data=base64.b64encode(arr.tobytes()).decode("ascii"))


def cloud_to_domain(cloud: CloudIn) -> NDArray[np.float64]:
    """Decode a trial's cloud to an (N, 3) float64 array.

    Raises:
        InvalidPointsError: bad base64 or a length that disagrees with ``count``.
    """
    try:
        raw = base64.b64decode(cloud.data, validate=True)
    except (binascii.Error, ValueError) as exc:
        raise InvalidPointsError("cloud.data is not valid base64", field="cloud.data") from exc
    points = points_from_bytes(raw)
    if points.shape[0] != cloud.count:
        raise InvalidPointsError(
            f"cloud.count is {cloud.count} but cloud.data holds {points.shape[0]} points", field="cloud.count"
        )
    return points
