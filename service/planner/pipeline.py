"""The in-process planner: ``plan(points, screw, options) -> PlanResult`` (DESIGN.md section 2).

Orchestration only; each step lives in its own module and is timed (``PlanResult.timing_ms``):

1. ``validate``, ``condition``, ``box``, ``faces`` (:mod:`service.planner.faces`): the cloud's
   shape and values; segmentation and the outlier filter
   (:mod:`screwmetric.geometry.conditioning`); the box (gravity-aligned by default, faces by the
   edge fit of :mod:`screwmetric.geometry.edges`); for each horizontal box axis whose face pair
   fits the gripper (none: ``object_too_wide``), {O}, the antipodal grid and the projection;
2. ``score``: every grid pair in one batch per face pair (network or SOCP), min-max normalised
   over all candidate pairs together; cells score the mean of their 4 corners; outside the
   network's training envelope, the SOCP at every occupied cell's measured contacts instead,
   with the reason (:func:`~service.planner.exact.scored_plans`);
   ``rerank`` (:mod:`service.planner.exact`): the SOCP at the best ``rerank`` cells' measured
   contacts sets the order their poses are tried in;
3. ``region``: each kept point takes the best score of its cells; the region is the points
   scoring at least ``threshold`` x the best occupied cell;
4. ``poses`` (:mod:`service.planner.poses`): contacts on the measured surface, reach, support and
   collision checks, ranking;
5. ``certify``: optional SOCP certificate per returned pose.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import replace
from functools import lru_cache
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from models.registry import DEFAULT_MODEL, load_model
from screwmetric.errors import InvalidInputError
from screwmetric.geometry.grid import all_cells
from screwmetric.geometry.screw import Screw
from screwmetric.geometry.se3 import transform_points
from screwmetric.socp.fast import solve_batch
from service.planner.exact import scored_plans
from service.planner.faces import FacePlan, PlanSetup, prepare
from service.planner.object_cloud import StageClock
from service.planner.poses import rank_poses
from service.planner.scoring import NetworkScorer, PairScorer, SocpScorer
from service.planner.sequence import (
    check_segments,
    grasp_runs,
    joint_cuts,
    joint_plans,
    moved_pose,
    run_region,
    score_turn,
    segment_motions,
)
from service.planner.task import ScrewSegment, Task
from service.planner.types import (
    GraspPose,
    GridCells,
    PlanOptions,
    PlanResult,
    PoseChecks,
    SequenceGrasp,
    SequencePlan,
)

Array = NDArray[np.float64]


class _RunPoses(NamedTuple):
    """A run of a sequence's segments: its face pairs, the cut its poses came from, the poses, their checks."""

    plans: list[FacePlan]
    cut: float
    poses: list[GraspPose]
    checks: PoseChecks


@lru_cache(maxsize=4)
def network_scorer(name: str = DEFAULT_MODEL) -> NetworkScorer:
    """The shipped model ``name`` as a scorer, loaded (and its checksum verified) once per process."""
    return NetworkScorer(load_model(name))


def warm_up(scorer: PairScorer | None = None) -> float:
    """Plan and re-score synthetic boxes so every compiled loop exists before the first request.

    numba compiles each kernel (:mod:`screwmetric.compiled`) on its first call, several seconds
    in all on a fresh machine, or loads it from its cache in a fraction of one; either way a
    request should not wait for it. Three calls reach every kernel a plan or a score takes: a box
    on a table with strays near it (segmentation, the outlier filter's dense voxel grid, the
    planner's loops), the same box with strays a metre out (the compact voxel grid,
    :mod:`screwmetric.geometry.voxels`), and a few grasps of it re-scored (the finger closing,
    :mod:`service.planner.finger_closing`).

    Returns:
        Seconds taken.
    """
    from screwmetric.geometry.synthetic import sensor_scene
    from service.planner.rescore import score_grasps

    start = time.perf_counter()
    scene = sensor_scene(extents=(0.16, 0.06, 0.21), n=2000, noise=0.001, outliers=0.02, table=0.3)
    plan(scene.points, scene.truth.screw, PlanOptions(env_contacts=scene.truth.env, segment="auto"), scorer=scorer)
    far = sensor_scene(extents=(0.16, 0.06, 0.21), n=2000, noise=0.001, outliers=0.1, outlier_range=1.0)
    options = PlanOptions(env_contacts=far.truth.env)
    plan(far.points, far.truth.screw, options, scorer=scorer)
    grasps = np.tile(np.eye(4), (3, 1, 1))  # from above at the top's centre, closing across the box
    grasps[:, :3, :3] = np.stack(
        [far.truth.rotation[:, 0], far.truth.rotation[:, 1], -far.truth.rotation[:, 2]], axis=1
    )
    grasps[:, :3, 3] = far.truth.center + np.outer([0.0, 0.02, -0.02], far.truth.rotation[:, 0])
    grasps[:, :3, 3] += (0.5 * far.truth.extents[2] - 0.01) * far.truth.rotation[:, 2]
    score_grasps(far.points, far.truth.screw, grasps, options)
    return time.perf_counter() - start


def plan(
    points: NDArray[np.floating[Any]],
    screw: Screw,
    options: PlanOptions | None = None,
    *,
    scorer: PairScorer | None = None,
    deadline: float | None = None,
) -> PlanResult:
    """Plan ranked grasps of one object for one task screw.

    Args:
        points: The object's partial cloud in the request frame, shape (N, 3), metres.
        screw: The task screw in the request frame (validated Plücker line).
        options: Plan options (defaults of DESIGN.md section 2 when ``None``).
        scorer: The pair scorer; by default the shipped network (``options.scorer == "network"``)
            or the SOCP (``"socp"``). The service injects its preloaded scorer here.
        deadline: A ``time.monotonic()`` time: past it, the plan stops at the end of the stage
            it is in (:class:`~screwmetric.errors.RequestTimeoutError`) instead of working on
            for an answer nobody waits for. ``None``: no limit.

    Returns:
        The bounding box, face pairs, grid, region, ranked poses and stage timings.

    Raises:
        InvalidPointsError, TooFewPointsError, DegenerateCloudError: bad cloud.
        ObjectTooWideError: no face pair fits the gripper.
        InvalidInputError: bad environment contacts or options.
        RequestTimeoutError: ``deadline`` passed.
    """
    opts = options or PlanOptions()
    clock = StageClock(deadline)
    if scorer is None:
        scorer = network_scorer() if opts.scorer == "network" else SocpScorer(opts.params)
    setup = prepare(points, screw, opts, deadline=deadline)
    clock.add(setup.timing_ms)
    face_plans, scorer, scorer_reason = scored_plans(setup, scorer, opts, clock.lap)
    best = max(float(fp.scores[fp.occupied].max()) for fp in face_plans)
    return _result(setup, face_plans, opts.threshold * best, scorer, scorer_reason, opts, clock)


def plan_sequence(
    points: NDArray[np.floating[Any]],
    segments: Sequence[ScrewSegment],
    options: PlanOptions | None = None,
    *,
    scorer: PairScorer | None = None,
    deadline: float | None = None,
) -> PlanResult:
    """Plan grasps of one object for a sequence of screws (:mod:`service.planner.sequence`).

    Every segment scores the same grid; the plan's :attr:`~PlanResult.sequence` holds each
    segment's scoring and the fewest grasps that serve the segments in order, with the object's
    pose where each is taken and set down. The result's region and poses are its first grasp's;
    a sequence of one segment plans as :func:`plan` does.

    Args:
        points: The object's partial cloud in the request frame, shape (N, 3), metres.
        segments: The task's segments (screws as at the start, request frame), at least one.
        options: Plan options; their ``env_contacts`` must be empty (each segment has its own).
        scorer: As for :func:`plan`.
        deadline: As for :func:`plan`.

    Raises:
        InvalidInputError: no segment, a bad angle, or ``env_contacts`` beside the segments.
        Everything :func:`plan` raises.
    """
    check_segments(segments)
    opts = options or PlanOptions()
    if opts.env_contacts:
        raise InvalidInputError(
            "with screws, give each segment its own env_contacts, not the plan's", field="env_contacts"
        )
    clock = StageClock(deadline)
    if scorer is None:
        scorer = network_scorer() if opts.scorer == "network" else SocpScorer(opts.params)
    setup = prepare(points, segments[0].screw, replace(opts, env_contacts=segments[0].env_contacts), deadline=deadline)
    clock.add(setup.timing_ms)
    motions = segment_motions(segments)
    scored = [
        score_turn(setup, seg, motion, scorer, opts, clock.lap) for seg, motion in zip(segments, motions, strict=False)
    ]
    found: dict[tuple[int, int], _RunPoses] = {}

    def run_poses(a: int, b: int) -> _RunPoses:
        if (a, b) not in found:
            # a run's joint region (and a turn's, scored along it) widened where its cells give
            # no pose (sequence.JOIN_CUTS)
            plans = scored[a].plans if a == b else joint_plans(scored, a, b)
            for cut in scored[a].cuts(opts.threshold) if a == b else joint_cuts(opts.threshold):
                found[a, b] = _RunPoses(plans, cut, *rank_poses(plans, cut, opts, setup.cloud.noise))
                if found[a, b].poses:
                    break
        return found[a, b]

    runs = grasp_runs([s.region for s in scored], lambda a, b: bool(run_poses(a, b).poses))
    clock.lap("sequence")
    plans, cut, poses, checks = run_poses(*runs[0])
    first = scored[0]
    result = _result(setup, plans, cut, first.scorer, first.scorer_reason, opts, clock, (poses, checks))
    frame = result.object_frame
    grasps = []
    for n, (a, b) in enumerate(runs):
        run = run_poses(a, b)
        poses = list(result.poses) if n == 0 else run.poses
        common = run_region(scored, a, b, run.plans, run.cut)
        grasps.append(
            SequenceGrasp(
                a,
                b,
                motions[a] @ frame,
                None if n == len(runs) - 1 else motions[b + 1] @ frame,
                common,
                tuple(moved_pose(p, motions[a]) for p in poses),
                run.checks,
            )
        )
    sequence = SequencePlan(
        tuple(s.summary(i, motions[i] @ frame) for i, s in enumerate(scored)),
        tuple(grasps),
        len(runs) == 1,
        len(runs) - 1,
    )
    return replace(result, sequence=sequence)


def plan_task(
    points: NDArray[np.floating[Any]],
    task: Task,
    options: PlanOptions | None = None,
    *,
    scorer: PairScorer | None = None,
    deadline: float | None = None,
) -> PlanResult:
    """:func:`plan` for one screw, :func:`plan_sequence` for a sequence of segments."""
    if isinstance(task, Screw):
        return plan(points, task, options, scorer=scorer, deadline=deadline)
    return plan_sequence(points, task, options, scorer=scorer, deadline=deadline)


def _result(
    setup: PlanSetup,
    face_plans: list[FacePlan],
    cut: float,
    scorer: PairScorer,
    scorer_reason: str | None,
    opts: PlanOptions,
    clock: StageClock,
    ranked: tuple[list[GraspPose], PoseChecks] | None = None,
) -> PlanResult:
    """Steps 3-5 on scored face pairs: the region at ``cut``, the ranked poses, the certificates.

    ``ranked``: the poses and their checks when the caller has ranked them already (a sequence's
    first grasp).
    """
    kept_scores = np.full(setup.points.shape[0], -np.inf)
    for fp in face_plans:
        kept_scores = np.maximum(kept_scores, fp.scores[fp.point_cells[:, 0], fp.point_cells[:, 1]])
    point_scores = np.full(setup.received, -np.inf)
    point_scores[setup.indices] = kept_scores
    in_region = kept_scores >= cut
    region = setup.indices[in_region]
    centroid = np.asarray(in_region @ setup.points, dtype=np.float64) / max(1, int(np.count_nonzero(in_region)))
    clock.lap("region")

    poses, checks = rank_poses(face_plans, cut, opts, setup.cloud.noise) if ranked is None else ranked
    clock.lap("poses")

    if opts.certify and poses:
        poses = _certify(poses, face_plans, opts)
    clock.lap("certify")

    best_fp = max(face_plans, key=lambda fp: float(fp.scores[fp.occupied].max()))
    grid_cells = _grid_cells(face_plans)
    return PlanResult(
        bounding_box=setup.box,
        object_frame=best_fp.faces.frame.transform(),
        contact_faces=tuple(fp.faces for fp in face_plans),
        grid=grid_cells,
        region_indices=region.astype(np.int64),
        region_scores=point_scores[region],
        region_centroid=centroid,
        point_scores=point_scores,
        cloud=setup.cloud,
        poses=tuple(poses),
        pose_checks=checks,
        gripper=opts.gripper,
        scorer="socp" if isinstance(scorer, SocpScorer) else "network",
        scorer_reason=scorer_reason,
        model=scorer.name,
        timing_ms=clock.total(),
    )


def _certify(poses: list[GraspPose], face_plans: list[FacePlan], opts: PlanOptions) -> list[GraspPose]:
    out = []
    for pose in poses:
        fp = face_plans[pose.faces]
        contacts = transform_points(fp.to_object, pose.contacts)[None]
        result = solve_batch(
            contacts, fp.grid.normals[:1], fp.screw.l, fp.env_points, fp.env_normals, fp.task_params(opts.params)
        ).result(0)
        out.append(replace(pose, certificate=result))
    return out


def _grid_cells(face_plans: list[FacePlan]) -> GridCells:
    """Every cell of every face pair, face pair by face pair, ``ci`` major."""
    parts = []
    for k, fp in enumerate(face_plans):
        ci, cj, xz = all_cells(fp.grid.xs, fp.grid.zs)  # ci major, as the scores' reshape
        local = np.zeros((ci.shape[0], 3))  # the cells' centres on the jaw plane y = 0 of {O}
        local[:, 0], local[:, 2] = xz[:, 0], xz[:, 1]
        centres = transform_points(fp.faces.frame.transform(), local)
        parts.append((np.full(ci.shape[0], k), ci, cj, fp.scores.reshape(-1), fp.occupied.reshape(-1), centres))
    faces, ci, cj, scores, occupied, centres = (np.concatenate(column) for column in zip(*parts, strict=True))
    return GridCells(faces.astype(np.int64), ci.astype(np.int64), cj.astype(np.int64), scores, occupied, centres)
