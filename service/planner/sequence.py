"""Tasks as sequences of screws: every segment scored on one grid, and the fewest grasps that serve them.

A task is a sequence of screw motions ``(S_1, theta_1), ..., (S_n, theta_n)``. Each screw is given
in the request frame as it is at the start and is fixed to the object, so the object's motion
before segment ``i`` is (right-handed turns, :func:`~screwmetric.geometry.screw.screw_motion`)

    ``M_1 = I,  M_{i+1} = M_i exp([S_i] theta_i)``

(``exp([M S] theta) = M exp([S] theta) M^-1`` for the screw moved by ``M``). In the object's frame
{O}, a body-fixed screw is the same line in every segment; what changes is the world:

* gravity in {O} at segment ``i`` is ``R_O^T R_i^T R_O g_1`` (``R_i`` the rotation of ``M_i``,
  ``R_O`` of ``T_request,O``, ``g_1`` the plan's gravity in {O}); once it leaves ``-z`` the
  network's training envelope no longer holds and the segment is scored by the exact SOCP
  (:func:`~service.planner.faces.scorer_for` says so);
* a segment's environment contacts are world points, given where they are at its start, so in
  the object's start frame they are ``M_i^-1 e``;
* the task moment's direction (DESIGN.md §4's ``eta l``, the net moment along ``l``) is the one
  the hand must supply at each scored pose (:func:`hand_screw`): the way the segment turns,
  ``u = sign(theta_i) l_i``, where the loads (gravity, contents, a mechanism) resist the turn or
  have no moment about its axis (the hand drives it), and ``-u`` where they drive it (the hand
  brakes it, and ``eta >= 0`` says it can hold the object back). A pour is driven against its
  contents and its return braked against them, so both ask for the moment about the pour's ``l``;
  the same pour turned the other way (``-theta``) asks for it about ``-l``.

Each segment scores the plan's grid as a plan does (:func:`~service.planner.exact.scored_plans`).
A segment that turns gravity in {O} (its axis not vertical) is scored **along its turn**, not only
where it starts: at ``M_i exp([S_i] t theta_i)`` for ``t = 0, 1/K, ..., 1``,
``K = ceil(|theta_i| / TURN_STEP)`` (:func:`turn_motions`; a 90 degree pour at 0, 30, 60 and 90
degrees), each sample with its gravity and the world's contacts where that turn puts them. A
pour's contents have no moment about the pour axis at its start; half way round they do, and a
grasp far from the centre of mass loses its hold there. Such a segment is scored by the exact
SOCP at every occupied cell and sample, a cell's eta its least over the samples, the cells'
scores those least etas min-max normalised (:func:`score_turn`). A cell's score relative to its
segment's best occupied cell is ``r_i``; segment ``i``'s region is the occupied cells with
``r_i >= threshold``, the plan's own region rule. A run of consecutive
segments ``a..b`` can be served by one grasp when their regions share a cell; its joint score is
``min_i r_i`` over the run and its region the cells scoring at least ``threshold``. The fewest
grasps come from extending each run as far as its regions keep a common cell: a run that
cannot be extended by one segment cannot be by more (a sub-run of a servable run is servable), so
the greedy cut is optimal for splitting a sequence into consecutive runs. A run of one segment
is that segment's plan as it stands (its scores, exact re-rank and poses). A run of several whose
common cells give no pose (the hand collides or cannot reach there, e.g. the shared cells lie by
the table) first widens its region, the cells of joint score at least each of :data:`JOIN_CUTS`
in turn (every segment still at least half its best), and is shortened from its end only when
none gives a pose: a regrasp costs a set-down, a new capture and a new approach (in the harness's
pour and return, plans with a regrasp succeeded 2 times in 15, those without 24 in 25), so the
planner regrasps only where the segments' regions part or the hand cannot reach what they share.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.pivot import EnvContact
from screwmetric.geometry.screw import Screw, screw_motion, transform_screw
from screwmetric.geometry.se3 import invert, transform_points
from screwmetric.socp.problem import MetricParams
from service.planner.exact import exact_plans, scored_plans
from service.planner.faces import FacePlan, PlanSetup, env_in_object
from service.planner.scoring import PairScorer, SocpScorer
from service.planner.task import ScrewSegment
from service.planner.types import GraspPose, PlanOptions, SegmentPlan

Array = NDArray[np.float64]

#: Gravity in {O} within this of the plan's (m/s^2) is the plan's: a turn about the vertical.
GRAVITY_TOLERANCE = 1e-9
#: The largest turn between two samples of a segment's turn that tilts gravity (radians; module docstring).
TURN_STEP = math.radians(30.0)
#: The joint scores a run of segments widens its region to, in turn, when its common cells at the
#: plan's threshold give no pose (module docstring); those above the plan's threshold are skipped.
JOIN_CUTS = (0.6, 0.5)


def joint_cuts(threshold: float) -> tuple[float, ...]:
    """The region cuts a run of several segments tries, in order: ``threshold``, then the lower :data:`JOIN_CUTS`."""
    return (threshold, *(c for c in JOIN_CUTS if c < threshold))


def segment_motions(segments: Sequence[ScrewSegment]) -> list[Array]:
    """``M_i``, the object's motion before each segment and after the last, request frame.

    Returns:
        ``len(segments) + 1`` transforms, shape (4, 4) each; the first is the identity.
    """
    motions = [np.eye(4)]
    for seg in segments:
        motions.append(motions[-1] @ screw_motion(seg.screw, seg.angle))
    return motions


def _moved_env(contacts: tuple[EnvContact, ...], motion: Array) -> tuple[EnvContact, ...]:
    """World contacts at a segment's start, in the request frame of the object's start pose (``M^-1 e``)."""
    back = invert(motion)
    out = []
    for e in contacts:
        point = transform_points(back, np.asarray(e.point, dtype=np.float64)[None])[0]
        normal = back[:3, :3] @ np.asarray(e.normal, dtype=np.float64)
        out.append(EnvContact(tuple(float(v) for v in point), tuple(float(v) for v in normal)))  # type: ignore[arg-type]
    return tuple(out)


def turn_motions(segment: ScrewSegment, motion: Array, up: Array) -> list[tuple[float, Array]]:
    """Where ``segment``'s turn is scored: ``(t theta_i, M_i exp([S_i] t theta_i))``, request frame.

    Args:
        segment: The segment (its screw as at the task's start, fixed to the object).
        motion: ``M_i``, the object's motion before the segment, shape (4, 4).
        up: The request frame's up, shape (3,) (gravity along ``-up``).

    Returns:
        ``(0, M_i)`` first, then, where the turn tilts gravity in the object's frame (``R^T up`` moves:
        the screw's axis is not vertical), one motion each :data:`TURN_STEP` or less along the turn
        and its end: ``t = k / K``, ``k = 1..K``, ``K = ceil(|theta_i| / TURN_STEP)``. A turn about
        the vertical, or no turn, is scored at its start alone.
    """
    steps = math.ceil(abs(segment.angle) / TURN_STEP - 1e-9)
    start_up = motion[:3, :3].T @ up
    out = [(0.0, motion)]
    for k in range(1, steps + 1):
        angle = segment.angle * k / steps
        at = motion @ screw_motion(segment.screw, angle)
        if np.max(np.abs(at[:3, :3].T @ up - start_up)) > GRAVITY_TOLERANCE:
            out.append((angle, at))
    return out


def segment_in_object(
    segment: ScrewSegment, motion: Array, to_object: Array, start: MetricParams, opts: PlanOptions
) -> tuple[Screw, Array, Array, MetricParams | None]:
    """``segment``'s task in an object-fixed frame {O} (``to_object``: ``T_O,request`` at the start).

    Args:
        segment: The segment (its screw fixed to the object, its contacts the world's).
        motion: ``M_i``, the object's motion before the segment, request frame, shape (4, 4).
        to_object: ``T_O,request``, shape (4, 4).
        start: The task's SOCP parameters in {O} at the start (its load, fixed to the object).
        opts: The plan's options (for the contacts' validation).

    Returns:
        ``(screw, env_points, env_normals, params)`` in {O}: shapes (E, 3) for the contacts;
        ``screw`` directed as the moment the hand must supply there (:func:`hand_screw`);
        ``params`` is ``start`` with gravity turned by ``M_i`` (module docstring), or ``None``
        where the segment's gravity is the start's (a turn about the vertical).
    """
    env_p, env_n = env_in_object(replace(opts, env_contacts=_moved_env(segment.env_contacts, motion)), to_object)
    rot_o = invert(to_object)[:3, :3]  # R_O
    gravity = rot_o.T @ motion[:3, :3].T @ rot_o @ np.asarray(start.gravity)
    params = None
    if np.max(np.abs(gravity - np.asarray(start.gravity))) > GRAVITY_TOLERANCE:
        params = start.with_updates(gravity=tuple(float(v) for v in gravity))
    used = start if params is None else params
    return hand_screw(transform_screw(to_object, segment.screw), segment.angle, used), env_p, env_n, params


#: Loads' moment about a turn's axis within this of zero (N m) drive it neither way.
MOMENT_TOLERANCE = 1e-9


def hand_screw(screw: Screw, angle: float, params: MetricParams) -> Screw:
    """``screw`` (in {O}) directed as the moment the hand must supply for a turn of ``angle`` (module docstring).

    ``u = sign(angle) l`` (``l`` for a zero angle) is the way the object turns. The loads' moment
    about the axis along ``u`` is ``tau_u = tau_O . u + m_u . F`` (``tau_O``, ``F``:
    :attr:`~screwmetric.socp.problem.MetricParams.load_moment` and ``load_force``, about {O}'s
    origin; ``(tau_O - q x F) . u`` for any ``q`` on the line, with ``q x u = m_u``). Where
    ``tau_u > 0`` the loads drive the turn and the hand brakes it: the screw is ``-u``; else ``u``.

    Args:
        screw: The segment's screw in {O}, as given.
        angle: The segment's turn about it, radians (right-handed about ``screw.l``).
        params: The SOCP parameters at the pose scored (its gravity, mass, centre of mass, load).
    """
    u = screw if angle >= 0.0 else screw.reversed()
    tau_u = float(params.load_moment @ np.asarray(u.l) + np.asarray(u.m) @ params.load_force)
    return u.reversed() if tau_u > MOMENT_TOLERANCE else u


def segment_setup(setup: PlanSetup, segment: ScrewSegment, motion: Array, opts: PlanOptions) -> PlanSetup:
    """The plan's setup with ``segment``'s task on every face pair (``motion``: ``M_i``).

    The grid, the cloud and the hand's checks stay the plan's (the grasp is fixed to the object).
    """
    faces = []
    for fp in setup.faces:
        screw, env_p, env_n, params = segment_in_object(
            segment, motion, fp.to_object, fp.task_params(opts.params), opts
        )
        params = fp.params if params is None else params
        faces.append(replace(fp, screw=screw, env_points=env_p, env_normals=env_n, params=params))
    return replace(setup, faces=tuple(faces))


@dataclass(frozen=True)
class ScoredSegment:
    """One segment's scored face pairs.

    Attributes:
        plans: The face pairs as the segment scores them.
        relative: Per pair, the cells' scores over the segment's best occupied cell's, shape (nx - 1, nz - 1).
        region: Per pair, the occupied cells of the segment's region.
        cut: The segment's region threshold on its own scores (``threshold`` x its best occupied cell's).
        scorer: The scorer that scored it (the SOCP outside the network's envelope).
        scorer_reason: Why it is not the one asked for, else ``None``.
        angles: Where along its turn it was scored, radians from its start (``(0,)``: at its start
            alone; :func:`turn_motions`).
    """

    plans: list[FacePlan]
    relative: list[Array]
    region: list[NDArray[np.bool_]]
    cut: float
    scorer: PairScorer
    scorer_reason: str | None
    angles: tuple[float, ...] = (0.0,)

    def cuts(self, threshold: float) -> tuple[float, ...]:
        """The cuts its poses are looked for at, in turn.

        Its own cut; for one scored along its turn (its scores the least of several, like a run's)
        the lower :func:`joint_cuts` after it, and last every occupied cell (cut 0): a turn has no
        regrasp to fall back on, so where the hand reaches none of the cells good all along the
        turn, its poses are the reachable cells that are best all along it.
        """
        return (self.cut,) if len(self.angles) == 1 else (*joint_cuts(threshold), 0.0)

    def summary(self, index: int, object_pose: Array) -> SegmentPlan:
        """What the response says of the segment (``object_pose``: ``T_request,O`` at its start)."""
        cells = int(sum(int(np.count_nonzero(r)) for r in self.region))
        used = "socp" if isinstance(self.scorer, SocpScorer) else "network"
        return SegmentPlan(index, object_pose, used, self.scorer_reason, cells, self.angles)


def score_segment(setup: PlanSetup, scorer: PairScorer, opts: PlanOptions, lap: Callable[[str], None]) -> ScoredSegment:
    """Score one segment's setup as a plan scores its face pairs, with its region."""
    plans, used, reason = scored_plans(setup, scorer, opts, lap)
    return _scored_segment(plans, used, reason, opts.threshold)


def _scored_segment(
    plans: list[FacePlan],
    used: PairScorer,
    reason: str | None,
    threshold: float,
    angles: tuple[float, ...] = (0.0,),
) -> ScoredSegment:
    """The segment of scored ``plans``: its cells relative to its best occupied cell, and its region."""
    best = max(float(fp.scores[fp.occupied].max()) for fp in plans)
    # every occupied cell scoring the worst (best 0): all of them are the region, as in a plan
    relative = [fp.scores / best if best > 0.0 else np.where(fp.occupied, 1.0, 0.0) for fp in plans]
    region = [fp.occupied & (r >= threshold) for fp, r in zip(plans, relative, strict=True)]
    return ScoredSegment(plans, relative, region, threshold * best, used, reason, angles)


def score_turn(
    setup: PlanSetup,
    segment: ScrewSegment,
    motion: Array,
    scorer: PairScorer,
    opts: PlanOptions,
    lap: Callable[[str], None],
) -> ScoredSegment:
    """Score ``segment`` (``motion``: ``M_i``) along its turn (module docstring; :func:`turn_motions`).

    A segment scored at its start alone is :func:`score_segment`'s, the network's with its exact
    re-rank inside the training envelope. One scored at several samples is scored by the exact
    SOCP at every occupied cell's measured contacts, a cell's eta its least over the samples
    (:func:`~service.planner.exact.exact_plans` ``along`` them): a tilted gravity lies outside any
    network's training data, and the least eta is what the grasp can do at the turn's hardest point.
    """
    turns = turn_motions(segment, motion, np.asarray(opts.up, dtype=np.float64))
    if len(turns) == 1:
        return score_segment(segment_setup(setup, segment, motion, opts), scorer, opts, lap)
    first, *later = (segment_setup(setup, segment, m, opts).faces for _, m in turns)
    plans = exact_plans(first, setup.cloud.noise, opts.params, tuple(later))
    lap("score")
    lap("rerank")
    degrees = ", ".join(f"{math.degrees(angle):.0f}" for angle, _ in turns)
    reason = f"gravity turns in the object's frame: the exact SOCP along the turn, the least eta at {degrees} degrees"
    return _scored_segment(plans, SocpScorer(opts.params), reason, opts.threshold, tuple(a for a, _ in turns))


def grasp_runs(
    regions: Sequence[Sequence[NDArray[np.bool_]]], has_pose: Callable[[int, int], bool] = lambda a, b: True
) -> list[tuple[int, int]]:
    """The fewest runs of consecutive segments whose regions share a cell (module docstring).

    Args:
        regions: Per segment, per face pair, the region's cells (boolean masks of one shape per pair).
        has_pose: Whether the run ``(first, last)`` yields a pose (the hand reaches a common cell
            without colliding); a run of several segments that does not is shortened from its end.

    Returns:
        ``(first, last)`` per run, inclusive, in order. A segment whose region is empty is a run
        of its own (no grasp serves it with another).
    """
    runs: list[tuple[int, int]] = []
    first = 0
    while first < len(regions):
        common = [r.copy() for r in regions[first]]
        last = first
        while last + 1 < len(regions):
            joined = [c & r for c, r in zip(common, regions[last + 1], strict=True)]
            if not any(j.any() for j in joined):
                break
            common, last = joined, last + 1
        while last > first and not has_pose(first, last):
            last -= 1
        runs.append((first, last))
        first = last + 1
    return runs


def joint_plans(segments: Sequence[ScoredSegment], first: int, last: int) -> list[FacePlan]:
    """The face pairs scored by a run's joint score ``min_i r_i`` (its order; no exact etas)."""
    out = []
    for k, fp in enumerate(segments[first].plans):
        joint = np.minimum.reduce([segments[i].relative[k] for i in range(first, last + 1)])
        out.append(fp.scored(joint).reranked(joint, np.full(joint.shape, np.nan)))
    return out


def run_region(segments: Sequence[ScoredSegment], first: int, last: int, plans: Sequence[FacePlan], cut: float) -> int:
    """The cells of run ``first..last``'s region.

    One segment's own region, or the occupied cells of the run's joint ``plans`` scoring at least
    ``cut``: the plans and cut its poses came from (not built again).
    """
    if first == last:
        return int(sum(int(np.count_nonzero(r)) for r in segments[first].region))
    return int(sum(int(np.count_nonzero(fp.occupied & (fp.scores >= cut))) for fp in plans))


def check_segments(segments: Sequence[ScrewSegment]) -> None:
    """A sequence has at least one segment and finite angles.

    Raises:
        InvalidInputError: an empty sequence or a non-finite angle (``field="screws"``).
    """
    if not segments:
        raise InvalidInputError("screws must hold at least one segment", field="screws")
    for i, seg in enumerate(segments):
        if not np.isfinite(seg.angle):
            raise InvalidInputError(f"screws[{i}].angle must be a finite number of radians", field="screws")


def moved_pose(pose: GraspPose, motion: Array) -> GraspPose:
    """A grasp fixed to the object, after the object moved by ``motion`` (request frame, (4, 4))."""
    rot = motion[:3, :3]
    return replace(
        pose,
        matrix=motion @ pose.matrix,
        pregrasp_matrix=motion @ pose.pregrasp_matrix,
        approach=rot @ pose.approach,
        closing=rot @ pose.closing,
        contacts=transform_points(motion, pose.contacts),
    )
