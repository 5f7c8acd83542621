"""Re-scoring given grasps: the fingers closed on the cloud, and the task's SOCP at the contacts.

A grasp from any generator, as ``T_request,tcp`` in our TCP convention
(:mod:`service.planner.grasp_conventions` converts the others), is scored on the object's
conditioned cloud (:func:`~service.planner.object_cloud.object_cloud`; steps 1-3 and their constants
are :mod:`service.planner.finger_closing`'s) with no box model of the
object, so it works on mugs, bottles and tools as on boxes. In the TCP frame (``y`` the closing
axis, ``z`` the approach):

1. **Closing.** The pads sweep the slab ``|x| <= finger_width / 2``,
   ``-finger_depth <= z <= finger_tip``; the fingers start open at ``opening / 2`` (the given
   opening, else the hand's largest) and close along ``-+y`` until they meet matter. Each pad
   meets the outer surface of the slab's points between the fingers on its side: for the
   ``+y`` pad the points ranked by ``o = y``, for the ``-y`` pad by ``o = -y``, measured as the
   plan's contacts are (:func:`~service.planner.contacts.outer_surface`: the 10th percentile from
   the outside, never the outermost point of a few, the median of the layer ``band`` deep below
   it). The contact is the layer's centroid in ``x, z`` on that surface. Fewer than
   :data:`MIN_POINTS` points between the fingers: ``no_contact``.
2. **Normals.** The cloud's surface normal at each contact: the plane fitted to the kept points
   within :data:`NORMAL_RADIUS` (the smallest principal axis of their covariance, the local fit
   open3d's ``estimate_normals`` makes at every point; here only at two points a candidate),
   turned to point into the object (against the pad's outward direction). A face parallel to the
   pads gives the pads' own normal; a slanted one tilts the friction cone, so a squeeze there
   holds less, which the SOCP sees. A surface facing more than :data:`EDGE_ANGLE_DEG` away from
   the pad is an edge or a rim it presses on (a can's far side that the camera never saw, where
   the pad meets the top's rim): that contact takes the pad's normal, at the outermost points.
3. **Checks,** in this order (the first that fails is the candidate's ``reason``):
   ``too_wide`` (the contacts are ``fit_margin`` short of the hand's opening or farther apart,
   as a plan's face pairs must fit, or matter lies under both fingers as they come down open:
   the object is wider there than the opening), ``collides`` (at least :data:`COLLISION_POINTS`
   points of the object or of the scene's other objects inside the palm or a finger at the
   candidate's opening, grown by ``collision_margin``; the fingers open the hand's clearance past
   each side's outermost points, its :data:`MIN_POINTS`-th, not its layer's median: a face tilted
   across the pad reaches past its median, and a noisy face's tail is at most those few points;
   the wider side sets the opening, as the fingers are
   symmetric about the TCP), ``below_support`` (a corner of the hand lower than
   ``support_clearance`` above the box's bottom: the object stands on something there, as in a
   plan).
4. **The SOCP** (DESIGN.md section 4) of every graspable candidate, in one batch per segment, in
   {O} of the object's box (origin at its centre, ``z`` = up, gravity ``-9.81 up``; the load's
   mass and centre of mass, default 0.5 kg at the box centre). A sequence of screws scores each
   segment with its gravity and environment contacts (:func:`~service.planner.sequence.segment_in_object`),
   along its turn where the turn tilts gravity, as a plan does (:func:`~service.planner.sequence.turn_motions`).
5. **Ranking.** A candidate's score is its eta min-max normalised over the feasible graspable
   candidates (one segment), or the least of those over the segments and their samples (a
   sequence; feasible means in every one). Graspable feasible candidates first, best score first
   (then eta; both to :data:`RANK_DIGITS` decimals, ties in the given order); then the
   graspable ones the SOCP finds infeasible; then the rest, in the order of their reasons and
   then as given.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from screwmetric.compiled import columns
from screwmetric.geometry.conditioning import CloudReport
from screwmetric.geometry.obb import OrientedBox, object_frame
from screwmetric.geometry.screw import Screw, transform_screw
from screwmetric.geometry.se3 import invert, transform_points
from screwmetric.socp.fast import solve_batch
from screwmetric.socp.normalise import min_max
from screwmetric.socp.problem import MetricParams
from service.planner.contacts import layer_band
from service.planner.faces import HAND_CHECK_POINTS, env_in_object
from service.planner.finger_closing import (
    ClosedFingers,
    below_support,
    close_fingers,
    with_normals,
)
from service.planner.gripper import Gripper
from service.planner.object_cloud import StageClock, object_cloud
from service.planner.sequence import check_segments, segment_in_object, segment_motions, turn_motions
from service.planner.task import Task
from service.planner.types import PlanOptions

Array = NDArray[np.float64]

#: Scores and etas (N m) that agree to this many decimals rank as equal, and such candidates keep
#: the order they were given in: the solver's tolerance is 1e-8, so a grasp and its twin with the
#: wrist turned over (the same contacts, the SOCP's variables in another order) differ by a few
#: 1e-9 N m, which would otherwise decide their order.
RANK_DIGITS = 6
#: Reasons a candidate cannot grasp, in the order they are checked (and ranked).
REASONS = ("no_contact", "too_wide", "collides", "below_support")


@dataclass(frozen=True)
class ScoredGrasp:
    """One candidate grasp, scored.

    Attributes:
        index: Its row in the request's grasps.
        rank: Its place in the answer (0 = best).
        reason: Why it cannot grasp (one of :data:`REASONS`), or ``None``.
        detail: One line for people about ``reason``, or ``None``.
        eta: SOCP eta at its contacts, N m (the least over a sequence's segments), or ``None``
            (not graspable, or infeasible).
        status: The SOCP's status (``optimal``, ``infeasible``, ...; over a sequence the first
            segment's that is not optimal), or ``None`` where not solved.
        score: Normalised over the feasible candidates, 0-1 (module docstring), or ``None``.
        segment_etas: eta per segment, N m (``None`` where infeasible or not solved).
        matrix: ``T_request,tcp`` in our TCP convention, shape (4, 4).
        pregrasp_matrix: The pose backed off ``pregrasp_distance`` along the approach, (4, 4).
        opening: How far to open the fingers before closing, metres.
        width: Distance between the contacts along the closing axis, metres (0 without contacts).
        contacts: The finger contacts, request frame, shape (2, 3) (``-y`` pad first; NaN
            without contacts).
        normals: Their inward unit normals, request frame, shape (2, 3) (NaN without contacts).
    """

    index: int
    rank: int
    reason: str | None
    detail: str | None
    eta: float | None
    status: str | None
    score: float | None
    segment_etas: tuple[float | None, ...]
    matrix: Array
    pregrasp_matrix: Array
    opening: float
    width: float
    contacts: Array
    normals: Array

    @property
    def graspable(self) -> bool:
        """Whether the fingers close on the object without a collision."""
        return self.reason is None


@dataclass(frozen=True)
class ScoreResult:
    """The candidates ranked, with the object they were scored on.

    Attributes:
        candidates: Every candidate, best first.
        box: The conditioned cloud's box (its centre the default centre of mass), request frame.
        object_frame: ``T_request,O`` of the SOCP's frame, shape (4, 4).
        cloud: What conditioning kept and removed.
        gripper: The hand the fingers were closed with.
        timing_ms: ``validate``, ``condition``, ``box``, ``contacts``, ``socp``, ``total``.
    """

    candidates: tuple[ScoredGrasp, ...]
    box: OrientedBox
    object_frame: Array
    cloud: CloudReport
    gripper: Gripper
    timing_ms: dict[str, float]


def _samples_in_object(
    task: Task, to_object: Array, start: MetricParams, opts: PlanOptions
) -> list[tuple[int, Screw, Array, Array, MetricParams]]:
    """Every scored sample's ``(segment, screw, env_points, env_normals, params)`` in {O}.

    One screw is one segment scored where it is; a segment of a sequence is scored along its turn
    where the turn tilts gravity (:func:`~service.planner.sequence.turn_motions`), one row a sample.
    """
    if isinstance(task, Screw):
        env_p, env_n = env_in_object(opts, to_object)
        return [(0, transform_screw(to_object, task), env_p, env_n, start)]
    check_segments(task)
    up = np.asarray(opts.up, dtype=np.float64)
    out = []
    for s, (seg, motion) in enumerate(zip(task, segment_motions(task), strict=False)):
        for _, at in turn_motions(seg, motion, up):
            screw, env_p, env_n, params = segment_in_object(seg, at, to_object, start, opts)
            out.append((s, screw, env_p, env_n, start if params is None else params))
    return out


def score_grasps(
    points: NDArray[np.floating[Any]],
    task: Task,
    T_request_tcp: Array,
    opts: PlanOptions,
    *,
    openings: Array | None = None,
    deadline: float | None = None,
) -> ScoreResult:
    """Score candidate grasps of one object's cloud for a task (module docstring).

    Args:
        points: The cloud, request frame, shape (N, 3), metres.
        task: One screw, or a sequence of segments (:class:`~service.planner.task.ScrewSegment`).
        T_request_tcp: The candidates in our TCP convention, shape (K, 4, 4).
        opts: The cloud's conditioning, the hand, the load and the contact model (a plan's options).
        openings: How far each candidate opens before closing, metres, shape (K,), or ``None``
            for the hand's largest (capped at it).
        deadline: A ``time.monotonic()`` time to stop by.

    Raises:
        InvalidPointsError, DegenerateCloudError, NoObjectFoundError: the cloud cannot be boxed.
        InvalidInputError: a bad task, load or environment contact.
        RequestTimeoutError: past ``deadline``.
    """
    clock = StageClock(deadline)
    obj = object_cloud(points, opts, clock.lap)
    g = opts.gripper
    count = T_request_tcp.shape[0]
    starts = (
        np.full(count, g.max_opening) if openings is None else np.minimum(np.asarray(openings, float), g.max_opening)
    )
    tree = cKDTree(obj.points, balanced_tree=False, compact_nodes=False)  # built in half the time, the same neighbours
    stride = max(1, -(-obj.points.shape[0] // HAND_CHECK_POINTS))  # the hand's checks: a plan's sparse cloud
    band = layer_band(obj.cloud.noise)
    cloud, sparse = columns(obj.points), columns(obj.points[::stride])
    scene = columns(obj.scene if obj.scene.shape[0] else np.zeros((0, 3)))
    closed = close_fingers(cloud, sparse, scene, T_request_tcp, g, opts, starts, band)
    low = below_support(T_request_tcp, g, closed.openings, obj, opts.support_clearance)
    closed = closed.failing(low, "below_support", "the hand reaches below the object's bottom")
    closed = with_normals(closed, T_request_tcp, tree, obj.points, band)
    clock.lap("contacts")

    frame = object_frame(obj.box, obj.up, 0)
    T_request_object = frame.transform()
    to_object = invert(T_request_object)
    g_norm = float(np.linalg.norm(opts.params.gravity))  # gravity along -up in the request frame, into {O}
    start_params = opts.params.with_updates(gravity=tuple(float(v) for v in to_object[:3, :3] @ (-g_norm * obj.up)))
    if opts.load is not None:
        start_params = opts.load.in_object(to_object, obj.box.center, start_params)
    samples = _samples_in_object(task, to_object, start_params, opts)
    ok = np.array([r is None for r in closed.reasons], dtype=bool)
    etas = np.full((len(samples), count), np.nan)
    statuses: list[list[str | None]] = [[None] * count for _ in samples]
    if ok.any():
        idx = np.flatnonzero(ok)
        contacts_o = transform_points(to_object, closed.contacts[idx].reshape(-1, 3)).reshape(-1, 2, 3)
        normals_o = closed.normals[idx] @ to_object[:3, :3].T
        for s, (_, screw, env_p, env_n, params) in enumerate(samples):
            solved = solve_batch(contacts_o, normals_o, screw.l, env_p, env_n, params)
            feasible = solved.feasible
            etas[s, idx] = np.where(feasible, solved.eta, np.nan)
            for j, i in enumerate(idx):
                statuses[s][i] = str(solved.status[j])
    clock.lap("socp")
    candidates = _ranked(closed, etas, statuses, [sample[0] for sample in samples], T_request_tcp, opts)
    return ScoreResult(candidates, obj.box, T_request_object, obj.cloud, g, clock.total())


def _ranked(
    closed: ClosedFingers,
    etas: Array,
    statuses: list[list[str | None]],
    segment_of: list[int],
    T_request_tcp: Array,
    opts: PlanOptions,
) -> tuple[ScoredGrasp, ...]:
    """The candidates, scored and in the order of the module docstring (5).

    ``etas`` and ``statuses`` hold a row per scored sample, ``segment_of`` its segment: a
    candidate's eta of a segment is its least over the segment's samples (``None`` where one is
    infeasible).
    """
    count = len(closed.reasons)
    rows_of = [np.flatnonzero(np.asarray(segment_of) == s) for s in range(segment_of[-1] + 1)]
    feasible = np.all(np.isfinite(etas), axis=0)
    scores = np.full(count, np.nan)
    if feasible.any():
        scores[feasible] = np.min(np.stack([min_max(row[feasible]) for row in etas]), axis=0)
    least = np.where(feasible, np.min(np.where(np.isfinite(etas), etas, np.inf), axis=0), np.nan)
    # ranked as the answer shows them: the solver's noise (1e-8) must not order a grasp and its twin
    shown_score, shown_eta = np.round(scores, RANK_DIGITS), np.round(least, RANK_DIGITS)

    def key(i: int) -> tuple[int, float, float, int]:
        reason = closed.reasons[i]
        if reason is not None:
            return (2 + REASONS.index(reason), 0.0, 0.0, i)
        if feasible[i]:
            return (0, -shown_score[i], -shown_eta[i], i)
        return (1, 0.0, 0.0, i)

    out = []
    for rank, i in enumerate(sorted(range(count), key=key)):
        reason, contacts = closed.reasons[i], closed.contacts[i]
        matrix = T_request_tcp[i]
        pregrasp = matrix.copy()
        pregrasp[:3, 3] -= opts.pregrasp_distance * matrix[:3, 2]
        segment_statuses = [row[i] for row in statuses]
        status = next((st for st in segment_statuses if st not in (None, "optimal")), segment_statuses[0])
        width = 0.0 if np.isnan(contacts).any() else float((contacts[1] - contacts[0]) @ matrix[:3, 1])
        out.append(
            ScoredGrasp(
                index=i,
                rank=rank,
                reason=reason,
                detail=closed.details[i],
                eta=float(least[i]) if feasible[i] else None,
                status=status if reason is None else None,
                score=float(scores[i]) if feasible[i] else None,
                segment_etas=tuple(
                    float(etas[rows, i].min()) if np.all(np.isfinite(etas[rows, i])) else None for rows in rows_of
                ),
                matrix=matrix,
                pregrasp_matrix=pregrasp,
                opening=float(closed.openings[i]),
                width=width,
                contacts=contacts,
                normals=closed.normals[i],
            )
        )
    return tuple(out)
