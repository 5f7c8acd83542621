"""The one converter between wire schemas (:mod:`service.schemas`) and domain types."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from screwmetric.errors import InvalidInputError, InvalidScrewError
from screwmetric.geometry.conditioning import CloudReport
from screwmetric.geometry.obb import OrientedBox
from screwmetric.geometry.pivot import EnvContact
from screwmetric.geometry.screw import Screw, screw_from_axis_point, screw_from_plucker
from screwmetric.geometry.se3 import pose_from_matrix, quaternions_from_rotations
from screwmetric.socp.problem import GraspInstance, MetricParams, make_instance
from screwmetric.socp.result import MetricResult
from service.planner.gripper_catalogue import resolve_gripper
from service.planner.task import ScrewSegment, Task, TaskLoad
from service.planner.types import GraspPose, GridCells, PlanOptions, PlanResult, SequencePlan
from service.schemas import (
    INCLUDE_PARTS,
    IncludePart,
    LoadIn,
    MetricRequest,
    MetricResponse,
    PlanParams,
    PlanResponse,
    ScrewIn,
    ScrewSegmentIn,
    TaskParams,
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
        external_force=(request.external_force[0], request.external_force[1], request.external_force[2]),
        external_torque=(request.external_torque[0], request.external_torque[1], request.external_torque[2]),
    )
    return instance, params


def metric_result_to_wire(result: MetricResult) -> MetricResponse:
    """The wire form of a metric result."""
    return MetricResponse.model_validate(result.to_dict())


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


def _env_contacts(contacts: Sequence[Any]) -> tuple[EnvContact, ...]:
    return tuple(
        EnvContact((e.point[0], e.point[1], e.point[2]), (e.normal[0], e.normal[1], e.normal[2])) for e in contacts
    )


def _segment_to_domain(segment: ScrewSegmentIn, index: int) -> ScrewSegment:
    try:
        screw = screw_to_domain(segment)
    except InvalidScrewError as exc:
        raise InvalidScrewError(f"screws[{index}]: {exc.message}", field="screws") from exc
    return ScrewSegment(screw, float(segment.angle), _env_contacts(segment.env_contacts))


def task_to_domain(params: TaskParams) -> Task:
    """The request's task: its ``screw``, or its ``screws`` as segments (exactly one of them).

    Raises:
        InvalidScrewError: neither or both given, or a bad line. (An empty ``screws`` is the
            planner's to refuse: :func:`~service.planner.sequence.check_segments`.)
    """
    if params.screws is not None and params.screw is not None:
        raise InvalidScrewError("give the task as screw or as screws, not both", field="screws")
    if params.screws is None:
        return screw_to_domain(params.screw if params.screw is not None else ScrewIn())
    return tuple(_segment_to_domain(seg, i) for i, seg in enumerate(params.screws))


def single_screw(task: Task) -> Screw:
    """The task's one screw, for what plans one screw only (FGE trials).

    Raises:
        InvalidInputError: a sequence of screws (``field="screws"``).
    """
    if isinstance(task, Screw):
        return task
    raise InvalidInputError("this operation takes one task screw (screw), not a sequence (screws)", field="screws")


def task_options(params: TaskParams) -> PlanOptions:
    """The options every request about one object's cloud sets: conditioning, the hand, the load, the contact model."""
    options = PlanOptions(
        up=_vec3(params.up),
        cloud_filter=params.cloud_filter,
        segment=params.segment,
        object_hint=None if params.object_hint is None else _vec3(params.object_hint),
        bbox_method=params.bbox_method,
        gripper=resolve_gripper(params.gripper.name, params.gripper.model_dump(exclude={"name"}, exclude_none=True)),
        env_contacts=_env_contacts(params.env_contacts),
        load=None if params.load is None else _load_to_domain(params.load),
    )
    if params.contact is not None:
        options = replace(options, params=replace(options.params, **params.contact.model_dump()))
    return options


def plan_params_to_domain(params: PlanParams) -> tuple[Task, PlanOptions]:
    """The task and planner options of a plan request (everything but the points)."""
    options = replace(
        task_options(params),
        grid_pitch=params.grid_pitch,
        threshold=params.threshold,
        max_poses=params.max_poses,
        scorer=params.scorer,
        heuristic=params.heuristic,
        certify=params.certify,
        rerank=params.rerank,
    )
    return task_to_domain(params), options


def _vec3(values: Sequence[float]) -> tuple[float, float, float]:
    return (float(values[0]), float(values[1]), float(values[2]))


def _load_to_domain(load: LoadIn) -> TaskLoad:
    com, point = (None if v is None else _vec3(v) for v in (load.com, load.point))
    return TaskLoad(float(load.mass), com, _vec3(load.force), point, _vec3(load.torque))


#: Decimals of the geometry a plan response carries: 1 micrometre for lengths, 1e-6 for unit vectors,
#: rotations, quaternions and the normalised scores (a depth camera measures to a millimetre; the
#: shortest repr of a rounded float is half as long as a full one, so ten poses fit in 8 KB).
WIRE_DECIMALS = 6


def wire(values: Any) -> Any:
    """An array (or number) of geometry as plain JSON numbers, rounded to :data:`WIRE_DECIMALS`."""
    return np.round(np.asarray(values, dtype=np.float64), WIRE_DECIMALS).tolist()


def pose_frame_body(matrix: np.ndarray) -> dict[str, list[float] | list[list[float]]]:
    """A rigid transform (4, 4) as a :class:`~service.schemas.PoseFrameOut`'s plain data."""
    pose = pose_from_matrix(matrix, validate=False)  # built by the planner as rigid transforms
    return {
        "position": wire(pose.position),
        "quaternion_xyzw": wire(pose.quaternion_xyzw),
        "matrix": wire(matrix),
    }


def bounding_box_body(box: OrientedBox, method: str) -> dict[str, Any]:
    """A box as a :class:`~service.schemas.BoundingBoxOut`'s plain data (request frame)."""
    return {"method": method, "center": wire(box.center), "rotation": wire(box.rotation), "extents": wire(box.extents)}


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
        "noise_m": None if report.noise is None else wire(report.noise),
        "support_plane": None
        if plane is None
        else {
            "normal": wire(plane.normal),
            "offset": wire(plane.offset),
            "points": int(plane.points),
        },
    }


def _grid_to_body(grid: GridCells) -> list[dict[str, Any]]:
    columns = zip(grid.faces.tolist(), grid.ci.tolist(), grid.cj.tolist(), wire(grid.score), strict=True)
    return [
        {"faces": faces, "ci": ci, "cj": cj, "score": score, "occupied": occupied, "center": center}
        for (faces, ci, cj, score), occupied, center in zip(
            columns, grid.occupied.tolist(), wire(grid.center), strict=True
        )
    ]


#: ``point_scores`` of a point that conditioning removed (scores are 0-1; JSON has no -inf).
REMOVED_POINT_SCORE = -1.0


def _region_to_body(result: PlanResult, with_points: bool) -> dict[str, Any]:
    scores = result.region_scores
    return {
        "count": int(result.region_indices.shape[0]),
        "score_min": wire(scores.min()) if scores.size else 0.0,
        "score_max": wire(scores.max()) if scores.size else 0.0,
        "centroid": wire(result.region_centroid),
        "indices": result.region_indices.tolist() if with_points else [],
        "scores": wire(scores) if with_points else [],
    }


def _poses_to_body(poses: Sequence[GraspPose]) -> list[dict[str, Any]]:
    """The poses of a plan body: each field of every pose converted in one array operation."""
    if not poses:
        return []
    matrix = np.stack([p.matrix for p in poses])  # (n, 4, 4)
    pregrasp = np.stack([p.pregrasp_matrix for p in poses])
    quaternions = quaternions_from_rotations(np.concatenate([matrix[:, :3, :3], pregrasp[:, :3, :3]]))
    columns = {
        "score": wire([p.score for p in poses]),
        "position": wire(matrix[:, :3, 3]),
        "quaternion_xyzw": wire(quaternions[: len(poses)]),
        "matrix": wire(matrix),
        "pregrasp_position": wire(pregrasp[:, :3, 3]),
        "pregrasp_quaternion_xyzw": wire(quaternions[len(poses) :]),
        "approach": wire(np.stack([p.approach for p in poses])),
        "closing": wire(np.stack([p.closing for p in poses])),
        "width": wire([p.width for p in poses]),
        "contacts": wire(np.stack([p.contacts for p in poses])),
    }
    return [
        {
            "rank": p.rank,
            **{name: values[k] for name, values in columns.items()},
            "approach_face": p.approach_face,
            "faces": p.faces,
            "certificate": None if p.certificate is None else _metric_body(p.certificate),
            "eta": p.eta,
        }
        for k, p in enumerate(poses)
    ]


def plan_result_to_body(
    result: PlanResult, frame_id: str, bbox_method: str = "gravity", include: Iterable[IncludePart] = ()
) -> dict[str, Any]:
    """The response body of a plan (DESIGN.md section 8) as plain JSON data, request frame.

    It has exactly the fields of :class:`~service.schemas.PlanResponse` (a test validates it) but is
    built without pydantic, since it sits on the hot path of every request. It is lean unless
    ``include`` names the heavy parts: ``grid`` (every cell), ``region_points`` (the region's point
    indices and scores) and ``point_scores`` (every received point's); left out, each is an empty
    list, as gRPC sends an empty repeated field.
    """
    wanted = set(include)
    parts = [part for part in INCLUDE_PARTS if part in wanted]
    box = result.bounding_box
    poses = _poses_to_body(result.poses)
    return {
        "frame_id": frame_id,
        "conventions": CONVENTIONS,
        "object_frame": pose_frame_body(result.object_frame),
        "bounding_box": bounding_box_body(box, bbox_method),
        "contact_faces": [
            {
                "index": f.index,
                "normal": wire(f.frame.rotation[:, 1]),
                "width": wire(f.width),
                "grid_shape": list(f.grid_shape),
                "object_frame": pose_frame_body(f.frame.transform()),
            }
            for f in result.contact_faces
        ],
        "include": parts,
        "grid": _grid_to_body(result.grid) if "grid" in parts else [],
        "region": _region_to_body(result, "region_points" in parts),
        "point_scores": wire(np.where(np.isfinite(result.point_scores), result.point_scores, REMOVED_POINT_SCORE))
        if "point_scores" in parts
        else [],
        "cloud": cloud_report_to_body(result.cloud),
        "poses": poses,
        "pose_checks": result.pose_checks.to_dict(),
        "gripper": result.gripper.to_dict(),
        "scorer": result.scorer,
        "scorer_reason": result.scorer_reason,
        "model": result.model,
        "timing_ms": {stage: round(ms, 3) for stage, ms in result.timing_ms.items()},
        "sequence": None if result.sequence is None else _sequence_to_body(result.sequence),
        "ros": None,  # format=ros: the use case adds service.ros.ros_answer
    }


def _sequence_to_body(sequence: SequencePlan) -> dict[str, Any]:
    segments = [
        {"index": s.index, "object_pose": pose_frame_body(s.object_pose), "scorer": s.scorer}
        | {"scorer_reason": s.scorer_reason, "region_cells": s.region_cells, "turn_angles": list(s.turn_angles)}
        for s in sequence.segments
    ]
    return {
        "segments": segments,
        "grasps": [
            {
                "first": g.first,
                "last": g.last,
                "object_pose": pose_frame_body(g.object_pose),
                "set_down_pose": None if g.set_down_pose is None else pose_frame_body(g.set_down_pose),
                "region_cells": g.region_cells,
                "poses": _poses_to_body(g.poses),
                "pose_checks": g.pose_checks.to_dict(),
            }
            for g in sequence.grasps
        ],
        "single_grasp": sequence.single_grasp,
        "regrasps": sequence.regrasps,
    }


def plan_result_to_wire(
    result: PlanResult, frame_id: str, bbox_method: str = "gravity", include: Iterable[IncludePart] = ()
) -> PlanResponse:
    """The response body as the validated :class:`~service.schemas.PlanResponse` model."""
    return PlanResponse.model_validate(plan_result_to_body(result, frame_id, bbox_method, include))


#: Conventions repeated in every plan response (DESIGN.md section 3).
CONVENTIONS = {
    "units": "metres, newtons, seconds, kilograms",
    "frames": "right-handed; T = [[R, p], [0, 1]] maps TCP coordinates to the request frame",
    "quaternion": "xyzw",
    "tcp": "z = approach (into the object), y = closing direction, x = y x z; origin midway between the fingertips",
}
