"""Planner step 6: ranked end-effector poses from the scored cells.

For every occupied cell above the cut (or random region points), the finger contacts on the
measured surface (:mod:`service.planner.contacts`), the grasp centre mid-way between them, and
approaches through the +x, -x and top faces of {O} (never the bottom). A pose is kept when the
fingers reach the centre, the hand stays above the support plane, and no point of the object or
of the scene's other objects is inside the hand's boxes; ranked by the exact re-rank's priority
(:mod:`service.planner.exact`; without it the cell score), then cell score, then top
approaches first, then nearness to the best cell.

The opening is the pose's own: the fingers open past the measured surface by the hand's
clearance (or by two noise sigmas, where the measurement is that uncertain), and past every point
of their footprint (:class:`~service.planner.clearance.SurfaceEnvelope`) but those within three
sigmas of it: a noisy face is a layer whose outermost points are noise, not matter. A pose whose
opening would exceed the hand's is dropped.

What was tried and why each dropped candidate was dropped comes back with the poses
(:class:`~service.planner.types.PoseChecks`): a plan without a pose says whether the surface was
too steep for the pads, the hand too narrow, the fingers too short, the table in the way, or the
cloud.
"""

from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from service.planner.faces import FacePlan
from service.planner.gripper import Gripper, box_corners, hand_boxes
from service.planner.types import POSE_REJECTIONS, GraspPose, PlanOptions, PoseChecks

Array = NDArray[np.float64]

#: Approach faces of {O}: name -> approach direction (TCP z) in {O}. The bottom is never used.
APPROACHES = {"+z": np.array([0.0, 0.0, -1.0]), "+x": np.array([-1.0, 0.0, 0.0]), "-x": np.array([1.0, 0.0, 0.0])}


def _tcp_rotation(approach: Array) -> Array:
    """TCP axes in {O}: z = approach, y = +y of {O} (the closing axis), x = y x z."""
    y = np.array([0.0, 1.0, 0.0])
    return np.stack([np.cross(y, approach), y, approach], axis=1)


#: TCP rotation in {O} for each approach face.
TCP_ROTATIONS = {face: _tcp_rotation(direction) for face, direction in APPROACHES.items()}


class _Candidates(NamedTuple):
    """Grasp centres to try, one row each (face pair ``k``, centre in that pair's {O}).

    ``tried``: the centres before the slope test (:attr:`~service.planner.types.PoseChecks.centres`).
    """

    score: Array  # (n,)
    priority: Array  # (n,) the order tried in: the exact re-rank's, else the score
    eta: Array  # (n,) the re-rank's exact eta, NaN where not solved
    k: NDArray[np.int64]  # (n,)
    centre: Array  # (n, 3); y mid-way between the measured contacts
    contacts: Array  # (n, 2, 3) in {O}
    width: Array  # (n,) distance between the contacts
    tried: int


def _grasp_centres(face_plans: list[FacePlan], cut: float, opts: PlanOptions, noise: float | None) -> _Candidates:
    """Every grasp centre to try, with its contacts on the measured surface.

    The occupied cells above the cut (``heuristic="cells"``) or up to ``4 * max_poses`` random
    region points per face pair (``"random"``), less those where the measured surface leans more
    than ``atan(mu)`` against the jaws (:func:`~service.planner.slopes.contacts_and_slopes`): the
    pads would slide off it, whatever the grid's box faces promise.
    """
    rng = np.random.default_rng(opts.seed) if opts.heuristic == "random" else None
    parts = []
    tried = 0
    for k, fp in enumerate(face_plans):
        if rng is None:  # "cells": argwhere lists each cell once
            cells = np.argwhere(fp.occupied & (fp.scores >= cut))
            xz = None
            unique, inverse = cells, np.arange(cells.shape[0])
        else:
            scores = fp.scores[fp.point_cells[:, 0], fp.point_cells[:, 1]]
            picked = rng.permutation(np.flatnonzero(scores >= cut))[: 4 * opts.max_poses]
            cells, xz = fp.point_cells[picked], fp.local[picked][:, [0, 2]]
            unique, inverse = np.unique(cells, axis=0, return_inverse=True)
        tried += cells.shape[0]
        if cells.shape[0] == 0:
            continue
        # One measurement of the cells and their neighbours: the contacts, and whether the surface
        # stays within the pads' friction cone (antipodal on the measured surface)
        measured, slopes = fp.measured(noise, np.ascontiguousarray(unique, dtype=np.int64))
        inverse = inverse.reshape(-1)
        contacts = measured.contacts[inverse].copy()
        holds = (slopes.max(axis=1) <= opts.params.mu)[inverse]
        cells, inverse, contacts = cells[holds], inverse[holds], contacts[holds]
        if xz is not None:
            xz = xz[holds]
        if cells.shape[0] == 0:
            continue
        if xz is not None:  # a random region point: its own x and z, its cell's surface
            contacts[:, :, 0] = xz[:, None, 0]
            contacts[:, :, 2] = xz[:, None, 1]
        centre = contacts.mean(axis=1)
        ci, cj = cells[:, 0], cells[:, 1]
        eta = np.full(ci.shape[0], np.nan) if fp.cell_eta is None else fp.cell_eta[ci, cj]
        parts.append((fp.scores[ci, cj], fp.priority[ci, cj], eta, np.full(ci.shape[0], k), centre, contacts))
    if not parts:
        empty = np.zeros(0)
        return _Candidates(
            empty, empty, empty, np.zeros(0, dtype=np.int64), np.zeros((0, 3)), np.zeros((0, 2, 3)), empty, tried
        )
    score, priority, eta, k_of, centre, contacts = (np.concatenate(column) for column in zip(*parts, strict=True))
    return _Candidates(
        score, priority, eta, k_of.astype(np.int64), centre, contacts, contacts[:, 1, 1] - contacts[:, 0, 1], tried
    )


@lru_cache(maxsize=8)
def _hand_bounds(gripper: Gripper) -> dict[str, Array]:
    """Per approach face, the hand boxes' corners in {O} for a grasp centre at the origin, closed.

    Shape (3 boxes, 2 (lower, upper), 3); boxes palm, left finger (+y), right finger (-y), with
    the fingers at opening 0: a grasp opened to ``w`` moves the left finger by ``+w/2`` and the
    right by ``-w/2`` along y (TCP y is {O}'s y for every approach). The TCP axes are signed {O}
    axes, so the boxes stay axis-aligned.
    """
    corners_tcp = np.stack([box_corners(b) for b in hand_boxes(gripper, 0.0)])  # (3, 8, 3)
    bounds = {}
    for face, rot in TCP_ROTATIONS.items():
        rotated = corners_tcp @ rot.T
        bounds[face] = np.stack([rotated.min(axis=1), rotated.max(axis=1)], axis=1)
    return bounds


def _footprints(gripper: Gripper, centre: Array) -> tuple[Array, Array, Array, Array]:
    """The fingers' footprint on the face plane per approach: ``(x_lo, x_hi, z_lo, z_hi)`` in {O}.

    Each finger spans ``finger_width`` across the approach and, along it, from ``finger_tip``
    past the TCP back to ``finger_depth`` behind it (the palm's face). Columns follow
    :data:`APPROACHES`: ``+z`` moves down (the fingers reach from the TCP up towards the palm),
    ``+x`` along -x, ``-x`` along +x; shapes (n, 3).
    """
    w, tip, depth = 0.5 * gripper.finger_width, gripper.finger_tip, gripper.finger_depth
    offsets = {"+z": (-w, w, -tip, depth), "+x": (-tip, depth, -w, w), "-x": (-depth, tip, -w, w)}
    table = np.array([offsets[face] for face in APPROACHES])  # (3 approaches, 4)
    cx, cz = centre[:, 0:1], centre[:, 2:3]
    return cx + table[:, 0], cx + table[:, 1], cz + table[:, 2], cz + table[:, 3]


#: Per hand box (palm, left, right), the sign of its y shift by half the opening, shape (3,).
_FINGER_SHIFT = np.array([0.0, 1.0, -1.0])
#: Per approach (columns of :data:`APPROACHES`), the axis of {O} the fingers reach along and the
#: sign of the centre's coordinate in ``half - sign * c``: how deep the TCP sits past that face.
_DEPTH_AXIS = np.array([2, 0, 0])
_DEPTH_SIGN = np.array([1.0, 1.0, -1.0])


def _poses(
    face_plans: list[FacePlan],
    cand: _Candidates,
    openings: Array,
    rows: NDArray[np.int64],
    approaches: NDArray[np.int64],
    pregrasp_distance: float,
) -> list[GraspPose]:
    """The poses of candidates ``rows`` through approaches ``approaches`` (best first), in the request frame.

    ``T_request,TCP = T_request,O [[R_O,TCP(approach), c], [0, 1]]``, all at once; the pre-grasp
    backs the TCP off along its approach (TCP z) by ``pregrasp_distance`` metres.
    """
    n = rows.shape[0]
    if n == 0:
        return []
    to_requests = np.stack([fp.faces.frame.transform() for fp in face_plans])  # T_request,O per pair
    k_of = cand.k[rows]
    to_request = to_requests[k_of]  # (n, 4, 4)
    tcp_in_object = np.tile(np.eye(4), (n, 1, 1))  # T_O,TCP
    tcp_in_object[:, :3, :3] = _TCP_ROTATION_STACK[approaches]
    tcp_in_object[:, :3, 3] = cand.centre[rows]
    matrix = to_request @ tcp_in_object
    pregrasp = matrix.copy()
    pregrasp[:, :3, 3] -= pregrasp_distance * matrix[:, :3, 2]
    # c_request = R c_O + p, per pose: (n, 3, 3) @ (n, 3, 2), back to (n, 2, 3)
    contacts = np.swapaxes(to_request[:, :3, :3] @ np.swapaxes(cand.contacts[rows], 1, 2), 1, 2)
    contacts += to_request[:, None, :3, 3]
    faces = list(APPROACHES)
    scores, widths, etas = cand.score[rows], openings[rows, approaches], cand.eta[rows]
    return [
        GraspPose(
            rank=r + 1,
            score=float(scores[r]),
            matrix=matrix[r],
            pregrasp_matrix=pregrasp[r],
            approach=matrix[r, :3, 2].copy(),
            closing=matrix[r, :3, 1].copy(),
            width=float(widths[r]),
            contacts=contacts[r],
            approach_face=faces[int(approaches[r])],
            faces=int(k_of[r]),
            eta=None if np.isnan(etas[r]) else float(etas[r]),
        )
        for r in range(n)
    ]


#: :data:`TCP_ROTATIONS` stacked in :data:`APPROACHES`' order, shape (3, 3, 3).
_TCP_ROTATION_STACK = np.stack([TCP_ROTATIONS[face] for face in APPROACHES])


def rank_poses(
    face_plans: list[FacePlan], cut: float, opts: PlanOptions, noise: float | None
) -> tuple[list[GraspPose], PoseChecks]:
    """Ranked poses of the cells scoring at least ``cut`` (module docstring), and what was checked.

    Args:
        face_plans: The scored face pairs.
        cut: Region threshold (``threshold`` x the best occupied cell's score).
        opts: Plan options (gripper, margins, ``max_poses``, heuristic).
        noise: The depth noise the box fit measured, metres (for the contacts), or ``None``.

    Returns:
        The poses, best first, and the checks' counts (why an empty list is empty).
    """
    cand = _grasp_centres(face_plans, cut, opts, noise)
    if cand.score.shape[0] == 0:
        return [], PoseChecks(cand.tried, cand.tried, 0, 0, 0, 0, 0, 0, 0)
    sigma = 0.0 if noise is None else float(noise)
    gripper = opts.gripper
    faces = list(APPROACHES)
    score, k_of, centre = cand.score, cand.k, cand.centre
    best = int(np.lexsort((-score, -cand.priority))[0])  # the first tried
    near = np.where(k_of == k_of[best], np.linalg.norm(centre - centre[best], axis=1), np.inf)
    # Every (centre, approach) candidate, checked at once: opening, reach, support plane, collisions.
    n_c, n_a = score.shape[0], len(faces)
    # 0: feasible; else 1 + the index in POSE_REJECTIONS of the first check failed
    rejected = np.zeros((n_c, n_a), dtype=np.int64)
    openings = np.zeros((n_c, n_a))
    bounds = np.stack([_hand_bounds(gripper)[face] for face in faces])  # (approach, box, lo/hi, 3)
    for k, fp in enumerate(face_plans):
        rows = np.flatnonzero(k_of == k)
        if rows.size == 0:
            continue
        half = 0.5 * fp.faces.frame.extents
        c = centre[rows]
        grid = fp.occupancy(opts.collision_voxel)
        scene = fp.scene_occupancy(opts.collision_voxel)
        # Clearance past the measured surface: the hand's own, or two noise sigmas where the
        # measurement is that uncertain; and past every point but those within three sigmas of
        # the contact (a noisy face is a layer: its outermost points are noise, not matter).
        beyond = max(gripper.clearance, 2.0 * sigma)
        half_width = 0.5 * cand.width[rows]
        outermost = fp.envelope().reach(*_footprints(gripper, c), c[:, 1:2])  # (n, approach)
        wanted = 2.0 * np.maximum(half_width[:, None] + beyond, outermost - 3.0 * sigma + opts.collision_margin)
        opening = np.minimum(gripper.max_opening, wanted)
        openings[rows] = opening
        # The hand's boxes per centre and approach, the fingers opened: (n, approach, box, lo/hi, 3)
        boxes = np.broadcast_to(bounds + c[:, None, None, None, :], (rows.size, n_a, 3, 2, 3)).copy()
        boxes[..., 1] += (0.5 * opening)[:, :, None, None] * _FINGER_SHIFT[None, None, :, None]
        depth = half[_DEPTH_AXIS] - _DEPTH_SIGN * c[:, _DEPTH_AXIS]  # (n, approach)
        above = boxes[:, :, :, 0, 2].min(axis=2) >= -half[2] + opts.support_clearance
        lo = boxes[:, :, :, 0].reshape(-1, 3) - opts.collision_margin
        hi = boxes[:, :, :, 1].reshape(-1, 3) + opts.collision_margin
        hits = grid.count_in_boxes(lo, hi)
        if scene is not None:
            hits = hits + scene.count_in_boxes(lo, hi)
        free = hits.reshape(rows.size, n_a, 3).sum(axis=2) == 0
        fits = wanted <= gripper.max_opening + 1e-12
        rejected[rows] = np.select([~fits, ~(depth <= gripper.finger_depth), ~above, ~free], [1, 2, 3, 4], 0)
    ok = rejected == 0
    counts = np.bincount(rejected.reshape(-1), minlength=1 + len(POSE_REJECTIONS))
    # Rank: priority (the exact re-rank's, else the cell score), cell score, then approach from
    # above, then nearness to the best cell.
    # (a stable sort of the feasible pairs in (centre, approach) order: ties keep that order)
    rows_ok, approaches_ok = np.nonzero(ok)
    from_side = np.array([face != "+z" for face in faces])[approaches_ok]
    order = np.lexsort((near[rows_ok], from_side, -score[rows_ok], -cand.priority[rows_ok]))
    picked = order[: opts.max_poses]
    rows_picked, approaches_picked = rows_ok[picked], approaches_ok[picked]
    poses = _poses(face_plans, cand, openings, rows_picked, approaches_picked, opts.pregrasp_distance)
    n_kept = cand.score.shape[0]
    rejections = dict(zip(POSE_REJECTIONS, (int(c) for c in counts[1:]), strict=True))
    checks = PoseChecks(
        centres=cand.tried,
        steep=cand.tried - n_kept,
        candidates=n_kept * n_a,
        feasible=int(counts[0]),
        returned=len(poses),
        **rejections,
    )
    return poses, checks
