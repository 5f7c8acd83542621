"""The in-process planner: ``plan(points, screw, options) -> PlanResult`` (DESIGN.md section 2).

Steps, each timed (``PlanResult.timing_ms``):

1. validate the cloud (shape, finite, at least ``min_points``) -- the screw is a validated
   :class:`~screwmetric.geometry.screw.Screw` in the request frame;
2. bounding box (gravity-aligned by default) and, for each horizontal box axis, the object frame
   {O} whose y is that axis; a face pair is a candidate if its separation plus ``fit_margin``
   fits the gripper's maximum opening (none: ``object_too_wide``);
3. for every candidate pair, an antipodal grid on its faces (pitch ``grid_pitch``);
4. scores of every pair in one batch per face pair (network or SOCP), min-max normalised over all
   candidate pairs together so that they compare;
5. cells (corners = grid nodes) score the mean of their 4 corners; the cloud is projected onto the
   faces; a cell is occupied when a point falls in it; each point takes the best score of its
   cells; the region is the points scoring at least ``threshold`` x the best occupied cell;
6. poses for occupied cells above the threshold (or random region points): the grasp centre
   mid-way between the faces, closing along the face normal, approaches through the +x, -x and
   top faces of {O} (never the bottom); a pose is kept when the fingers reach the centre, the
   hand stays above the support plane and no cloud point is inside the hand's boxes; ranked by
   cell score, then top approaches first, then nearness to the best cell;
7. optional SOCP certificate per returned pose.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from models.registry import DEFAULT_MODEL, load_model
from screwmetric.errors import InvalidInputError, ObjectTooWideError
from screwmetric.geometry.cloud import validate_points
from screwmetric.geometry.grid import FaceGrid, face_grid
from screwmetric.geometry.obb import OrientedBox, bounding_box, object_frame
from screwmetric.geometry.screw import Screw, transform_screw
from screwmetric.geometry.se3 import invert, make_transform, transform_points
from screwmetric.socp.fast import solve_batch
from service.planner.collision import OccupancyGrid
from service.planner.gripper import Gripper, box_corners, hand_boxes
from service.planner.scoring import NetworkScorer, PairScorer, SocpScorer, min_max
from service.planner.types import ContactFaces, GraspPose, GridCell, PlanOptions, PlanResult

Array = NDArray[np.float64]

#: Approach faces of {O}: name -> approach direction (TCP z) in {O}. The bottom is never used.
APPROACHES = {"+z": np.array([0.0, 0.0, -1.0]), "+x": np.array([-1.0, 0.0, 0.0]), "-x": np.array([1.0, 0.0, 0.0])}


@lru_cache(maxsize=4)
def network_scorer(name: str = DEFAULT_MODEL) -> NetworkScorer:
    """The shipped model ``name`` as a scorer, loaded (and its checksum verified) once per process."""
    return NetworkScorer(load_model(name))


@dataclass
class _FacePlan:
    """Working state of one candidate face pair."""

    faces: ContactFaces
    to_object: Array  # T_O,request
    screw: Screw  # in {O}
    env_points: Array
    env_normals: Array
    grid: FaceGrid
    raw: Array  # scores of the grid nodes
    cell_scores: Array = field(default_factory=lambda: np.zeros((0, 0)))  # (nx - 1, nz - 1)
    occupied: NDArray[np.bool_] = field(default_factory=lambda: np.zeros((0, 0), dtype=bool))
    point_cells: NDArray[np.int64] = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    local: Array = field(default_factory=lambda: np.zeros((0, 3)))  # cloud in {O}
    _occupancy: OccupancyGrid | None = None

    def occupancy(self, voxel: float) -> OccupancyGrid:
        """The cloud's voxel occupancy in {O} (built on first use)."""
        if self._occupancy is None:
            half = 0.5 * self.faces.frame.extents
            self._occupancy = OccupancyGrid(self.local, -half, half, voxel)
        return self._occupancy


def _candidate_faces(box: OrientedBox, up: Array, options: PlanOptions) -> list[ContactFaces]:
    frames = [object_frame(box, up, axis) for axis in (0, 1)]
    widths = [float(f.extents[1]) for f in frames]
    fits = [
        ContactFaces(axis, f, w, (0, 0))
        for axis, (f, w) in enumerate(zip(frames, widths, strict=True))
        if w + options.fit_margin <= options.gripper.max_opening
    ]
    if not fits:
        raise ObjectTooWideError(
            f"the object is too wide for the gripper: its narrowest horizontal side is {min(widths):.3f} m, and "
            f"{options.gripper.name} opens {options.gripper.max_opening:.3f} m (with a {options.fit_margin:.3f} m "
            "margin); grasp a narrower object or use a wider gripper",
            field="points",
        )
    return fits


def _env_in_object(options: PlanOptions, to_object: Array) -> tuple[Array, Array]:
    if not options.env_contacts:
        return np.zeros((0, 3)), np.zeros((0, 3))
    points = np.array([e.point for e in options.env_contacts], dtype=np.float64)
    normals = np.array([e.normal for e in options.env_contacts], dtype=np.float64)
    if not (np.all(np.isfinite(points)) and np.all(np.isfinite(normals))):
        raise InvalidInputError("environment contacts must be finite", field="env_contacts")
    norms = np.linalg.norm(normals, axis=1)
    if np.any(np.abs(norms - 1.0) > 1e-3):
        raise InvalidInputError("environment contact normals must be unit vectors", field="env_contacts")
    return transform_points(to_object, points), (normals / norms[:, None]) @ to_object[:3, :3].T


def _project(fp: _FacePlan, points: Array) -> None:
    """Project the cloud onto the faces: its cell per point, the occupied cells."""
    local = transform_points(fp.to_object, points)
    xs, zs = fp.grid.xs, fp.grid.zs
    ci = np.clip(np.floor((local[:, 0] - xs[0]) / (xs[1] - xs[0])).astype(np.int64), 0, xs.shape[0] - 2)
    cj = np.clip(np.floor((local[:, 2] - zs[0]) / (zs[1] - zs[0])).astype(np.int64), 0, zs.shape[0] - 2)
    occupied = np.zeros((xs.shape[0] - 1, zs.shape[0] - 1), dtype=bool)
    occupied[ci, cj] = True
    fp.local, fp.point_cells, fp.occupied = local, np.stack([ci, cj], axis=1), occupied


def _tcp_rotation(approach: Array) -> Array:
    """TCP axes in {O}: z = approach, y = +y of {O} (the closing axis), x = y x z."""
    y = np.array([0.0, 1.0, 0.0])
    return np.stack([np.cross(y, approach), y, approach], axis=1)


#: TCP rotation in {O} for each approach face.
TCP_ROTATIONS = {face: _tcp_rotation(direction) for face, direction in APPROACHES.items()}


@dataclass
class PlanSetup:
    """The score-independent part of a plan.

    The validated cloud, its box, and the candidate face pairs with their grids, the screw and the
    environment in each {O}, and the cloud projected on each pair's faces.
    """

    points: Array
    box: OrientedBox
    faces: list[_FacePlan]


def prepare(points: NDArray[np.floating[Any]], screw: Screw, opts: PlanOptions) -> PlanSetup:
    """Steps 1-3 and the projection of step 5 (see the module docstring)."""
    pts = validate_points(points, min_points=opts.min_points)
    up = np.asarray(opts.up, dtype=np.float64)
    if up.shape != (3,) or not np.all(np.isfinite(up)) or np.linalg.norm(up) < 1e-9:
        raise InvalidInputError(f"up must be a non-zero 3-vector, got {list(opts.up)}", field="up")
    up = up / np.linalg.norm(up)
    box = bounding_box(pts, opts.bbox_method, up)
    face_plans: list[_FacePlan] = []
    for k, candidate in enumerate(_candidate_faces(box, up, opts)):
        to_object = invert(candidate.frame.transform())
        env_p, env_n = _env_in_object(opts, to_object)
        grid = face_grid(candidate.frame.extents, opts.grid_pitch)
        faces = ContactFaces(k, candidate.frame, candidate.width, grid.shape)
        fp = _FacePlan(faces, to_object, transform_screw(to_object, screw), env_p, env_n, grid, np.zeros(0))
        _project(fp, pts)
        face_plans.append(fp)
    return PlanSetup(pts, box, face_plans)


def score_cells(setup: PlanSetup, scorer: PairScorer) -> list[Array]:
    """Step 4 and the cell scores of step 5: per face pair, shape (nx - 1, nz - 1), in [0, 1]."""
    raws = [scorer(fp.grid.contacts, fp.grid.normals, fp.screw, fp.env_points, fp.env_normals) for fp in setup.faces]
    normalised = min_max(np.concatenate(raws))
    cells, offset = [], 0
    for fp, raw in zip(setup.faces, raws, strict=True):
        nx, nz = fp.grid.shape
        nodes = normalised[offset : offset + nx * nz].reshape(nx, nz)
        offset += raw.shape[0]
        cells.append(0.25 * (nodes[:-1, :-1] + nodes[1:, :-1] + nodes[:-1, 1:] + nodes[1:, 1:]))
    return cells


def plan(
    points: NDArray[np.floating[Any]],
    screw: Screw,
    options: PlanOptions | None = None,
    *,
    scorer: PairScorer | None = None,
) -> PlanResult:
    """Plan ranked grasps of one object for one task screw.

    Args:
        points: The object's partial cloud in the request frame, shape (N, 3), metres.
        screw: The task screw in the request frame (validated Plücker line).
        options: Plan options (defaults of DESIGN.md section 2 when ``None``).
        scorer: The pair scorer; by default the shipped network (``options.scorer == "network"``)
            or the SOCP (``"socp"``). The service injects its preloaded scorer here.

    Returns:
        The bounding box, face pairs, grid, region, ranked poses and stage timings.

    Raises:
        InvalidPointsError, TooFewPointsError, DegenerateCloudError: bad cloud.
        ObjectTooWideError: no face pair fits the gripper.
        InvalidInputError: bad environment contacts or options.
    """
    opts = options or PlanOptions()
    timing: dict[str, float] = {}
    t0 = tick = time.perf_counter()

    def lap(stage: str) -> None:
        nonlocal tick
        now = time.perf_counter()
        timing[stage] = (now - tick) * 1e3
        tick = now

    if scorer is None:
        scorer = network_scorer() if opts.scorer == "network" else SocpScorer(opts.params)
    setup = prepare(points, screw, opts)
    face_plans = setup.faces
    lap("prepare")

    for fp, cells in zip(face_plans, score_cells(setup, scorer), strict=True):
        fp.cell_scores = cells
    lap("score")

    point_scores = np.full(setup.points.shape[0], -np.inf)
    for fp in face_plans:
        point_scores = np.maximum(point_scores, fp.cell_scores[fp.point_cells[:, 0], fp.point_cells[:, 1]])
    best = max(float(fp.cell_scores[fp.occupied].max()) for fp in face_plans)
    cut = opts.threshold * best
    region = np.flatnonzero(point_scores >= cut)
    lap("region")

    poses = _poses(face_plans, cut, opts)
    lap("poses")

    if opts.certify and poses:
        poses = _certify(poses, face_plans, opts)
    lap("certify")

    best_fp = max(face_plans, key=lambda fp: float(fp.cell_scores[fp.occupied].max()))
    grid_cells = _grid_cells(face_plans, opts.include_grid)
    timing["total"] = (time.perf_counter() - t0) * 1e3
    return PlanResult(
        bounding_box=setup.box,
        object_frame=best_fp.faces.frame.transform(),
        contact_faces=tuple(fp.faces for fp in face_plans),
        grid=grid_cells,
        region_indices=region.astype(np.int64),
        region_scores=point_scores[region],
        point_scores=point_scores,
        poses=tuple(poses),
        gripper=opts.gripper,
        scorer="socp" if isinstance(scorer, SocpScorer) else "network",
        model=scorer.name,
        timing_ms=timing,
    )


def _cell_center(fp: _FacePlan, ci: int, cj: int) -> Array:
    xs, zs = fp.grid.xs, fp.grid.zs
    return np.array([0.5 * (xs[ci] + xs[ci + 1]), 0.0, 0.5 * (zs[cj] + zs[cj + 1])])


def _grasp_centres(face_plans: list[_FacePlan], cut: float, opts: PlanOptions) -> list[tuple[float, int, Array]]:
    """(score, face index, centre in {O}) of every grasp centre to try."""
    centres: list[tuple[float, int, Array]] = []
    if opts.heuristic == "cells":
        for k, fp in enumerate(face_plans):
            for ci, cj in np.argwhere(fp.occupied & (fp.cell_scores >= cut)):
                centres.append((float(fp.cell_scores[ci, cj]), k, _cell_center(fp, int(ci), int(cj))))
        return centres
    rng = np.random.default_rng(opts.seed)
    for k, fp in enumerate(face_plans):
        scores = fp.cell_scores[fp.point_cells[:, 0], fp.point_cells[:, 1]]
        inside = np.flatnonzero(scores >= cut)
        for idx in rng.permutation(inside)[: 4 * opts.max_poses]:
            centre = np.array([fp.local[idx, 0], 0.0, fp.local[idx, 2]])
            centres.append((float(scores[idx]), k, centre))
    return centres


def _hand_bounds(gripper: Gripper, opening: float) -> dict[str, Array]:
    """Per approach face, the hand boxes' corners in {O} for a grasp centre at the origin.

    Shape (3 boxes, 2 (lower, upper), 3). The TCP axes are signed {O} axes, so the boxes stay
    axis-aligned.
    """
    corners_tcp = np.stack([box_corners(b) for b in hand_boxes(gripper, opening)])  # (3, 8, 3)
    bounds = {}
    for face, rot in TCP_ROTATIONS.items():
        rotated = corners_tcp @ rot.T
        bounds[face] = np.stack([rotated.min(axis=1), rotated.max(axis=1)], axis=1)
    return bounds


def _poses(face_plans: list[_FacePlan], cut: float, opts: PlanOptions) -> list[GraspPose]:
    centres = _grasp_centres(face_plans, cut, opts)
    if not centres:
        return []
    gripper = opts.gripper
    faces = list(APPROACHES)
    score = np.array([c[0] for c in centres])
    k_of = np.array([c[1] for c in centres])
    centre = np.array([c[2] for c in centres])
    best = int(np.argmax(score))
    near = np.where(k_of == k_of[best], np.linalg.norm(centre - centre[best], axis=1), np.inf)
    # Every (centre, approach) candidate, checked at once: reach, support plane, collisions.
    n_c, n_a = len(centres), len(faces)
    ok = np.zeros((n_c, n_a), dtype=bool)
    openings = [gripper.opening_for(fp.faces.width) for fp in face_plans]
    for k, fp in enumerate(face_plans):
        rows = np.flatnonzero(k_of == k)
        if rows.size == 0:
            continue
        half = 0.5 * fp.faces.frame.extents
        c = centre[rows]
        bounds = _hand_bounds(gripper, openings[k])
        grid = fp.occupancy(opts.collision_voxel)
        for a, face in enumerate(faces):
            reach = {"+z": half[2] - c[:, 2], "+x": half[0] - c[:, 0], "-x": half[0] + c[:, 0]}[face]
            boxes = bounds[face][None] + c[:, None, None, :]  # (n, 3 boxes, lo/hi, 3)
            above = boxes[:, :, 0, 2].min(axis=1) >= -half[2] + opts.support_clearance
            lo = boxes[:, :, 0].reshape(-1, 3) - opts.collision_margin
            hi = boxes[:, :, 1].reshape(-1, 3) + opts.collision_margin
            free = grid.count_in_boxes(lo, hi).reshape(-1, 3).sum(axis=1) == 0
            ok[rows, a] = (reach <= gripper.finger_depth) & above & free
    # Rank: cell score, then approach from above, then nearness to the best cell.
    order = sorted(
        ((i, a) for i in range(n_c) for a in range(n_a) if ok[i, a]),
        key=lambda ia: (-score[ia[0]], faces[ia[1]] != "+z", near[ia[0]]),
    )
    poses: list[GraspPose] = []
    for i, a in order[: opts.max_poses]:
        k, face, c = int(k_of[i]), faces[a], centre[i]
        fp = face_plans[k]
        half = 0.5 * fp.faces.frame.extents
        to_request = fp.faces.frame.transform()
        matrix = to_request @ make_transform(TCP_ROTATIONS[face], c)
        approach = matrix[:3, 2].copy()
        pregrasp = matrix.copy()
        pregrasp[:3, 3] -= opts.pregrasp_distance * approach
        contacts_obj = np.array([[c[0], -half[1], c[2]], [c[0], half[1], c[2]]])
        poses.append(
            GraspPose(
                rank=len(poses) + 1,
                score=float(score[i]),
                matrix=matrix,
                pregrasp_matrix=pregrasp,
                approach=approach,
                closing=matrix[:3, 1].copy(),
                width=openings[k],
                contacts=transform_points(to_request, contacts_obj),
                approach_face=face,
                faces=k,
            )
        )
    return poses


def _certify(poses: list[GraspPose], face_plans: list[_FacePlan], opts: PlanOptions) -> list[GraspPose]:
    out = []
    for pose in poses:
        fp = face_plans[pose.faces]
        contacts = transform_points(fp.to_object, pose.contacts)[None]
        result = solve_batch(
            contacts, fp.grid.normals[:1], fp.screw.l, fp.env_points, fp.env_normals, opts.params
        ).result(0)
        out.append(replace(pose, certificate=result))
    return out


def _grid_cells(face_plans: list[_FacePlan], include_all: bool) -> tuple[GridCell, ...]:
    cells: list[GridCell] = []
    for k, fp in enumerate(face_plans):
        xs, zs = fp.grid.xs, fp.grid.zs
        ci, cj = np.meshgrid(np.arange(xs.shape[0] - 1), np.arange(zs.shape[0] - 1), indexing="ij")
        keep = np.ones_like(fp.occupied) if include_all else fp.occupied
        ci, cj = ci[keep], cj[keep]
        centres = np.stack([0.5 * (xs[ci] + xs[ci + 1]), np.zeros(ci.shape[0]), 0.5 * (zs[cj] + zs[cj + 1])], axis=1)
        centres = transform_points(fp.faces.frame.transform(), centres)
        scores, occupied = fp.cell_scores[ci, cj], fp.occupied[ci, cj]
        cells.extend(
            GridCell(k, int(i), int(j), float(sc), bool(oc), c)
            for i, j, sc, oc, c in zip(ci, cj, scores, occupied, centres, strict=True)
        )
    return tuple(cells)
