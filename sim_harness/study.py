"""The simulated study: the harness as a client of the service, trial files for the FGE worker.

For each object (:func:`study_objects`, a fixed interleaving of the catalogue's boxes,
cylinders and models):

* **random screws** (the paper's 400-trial protocol, ``--screws`` per object): one capture, then
  for each screw a plan through the client and a trial file (executed only with
  ``execute_random``);
* **tasks** (``pivot``, ``pour``, ``screw``; ``task_trials`` each, cycling over the eligible
  objects with a new placement every time): capture, plan, pick the best-ranked pose that
  :func:`~sim_harness.execute.feasible` passes (when none of the region's poses does, plan once
  more with the region widened to :data:`WIDE_THRESHOLD`), execute and measure
  (:func:`~sim_harness.execute.execute_task`); then put the world back and do the same with the
  task-agnostic baseline — the feasible pose nearest the box centre among every pose the service
  finds (threshold 0.001, up to 200 poses).

Every trial writes ``OUT/trials/<trial_id>.json`` (format ``screwgrasp.trial``; ``meta`` holds the
outcomes, ``meta.success`` ours). ``OUT/summary.json`` and ``OUT/summary.md`` give success per
task and object for both.
"""

from __future__ import annotations

import json
import time
from collections import defaultdict
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike
from screwgrasp_client import GraspServiceError, PlanResult
from screwgrasp_client.trials import make_trial, write_trial

from sim_harness.camera import PartialCloud, capture_object_cloud, remove_outliers
from sim_harness.execute import Outcome, execute_task, first_feasible
from sim_harness.objects import CATALOGUE, ObjectSpec
from sim_harness.recording import StudyRecording
from sim_harness.robot import PandaRobot
from sim_harness.scene import DEFAULT_OBJECT_XY, Scene
from sim_harness.tasks import Task, make_task

EXECUTED_TASKS = ("pivot", "pour", "screw")
#: Region threshold of the second plan when no pose of the default region (0.7) is feasible.
WIDE_THRESHOLD = 0.3


class PlanClient(Protocol):
    """What the study needs of a client: :class:`~screwgrasp_client.GraspClient` or the gRPC one."""

    def plan(
        self,
        points: ArrayLike,
        *,
        screw_axis: Any = None,
        screw_point: Any = None,
        env_contacts: Any = None,
        max_poses: int | None = None,
        threshold: float | None = None,
    ) -> PlanResult:
        """Plan grasps of a cloud for a task screw."""
        ...


def study_objects(n: int | None = None) -> list[ObjectSpec]:
    """The first ``n`` objects of the catalogue, boxes, cylinders and models interleaved."""
    groups = [[o for o in CATALOGUE if o.kind == kind] for kind in ("box", "cylinder", "urdf")]
    order: list[ObjectSpec] = []
    while any(groups):
        for g in groups:
            if g:
                order.append(g.pop(0))
    return order[: len(order) if n is None else n]


def eligible(spec: ObjectSpec, task: str) -> bool:
    """Whether ``task`` makes sense for an object: pivots for boxes, pouring and screwing for tall objects."""
    height = spec.extents[2]
    if task == "pivot":
        return spec.kind == "box" and height >= 0.07
    if task == "pour":
        return spec.kind in ("box", "cylinder") and height >= 0.09
    if task == "screw":
        return spec.kind in ("box", "cylinder") and height >= 0.06
    return True


@dataclass(frozen=True)
class StudyConfig:
    """What a study runs.

    Attributes:
        objects: Objects for the random-screw protocol (40 in the paper's).
        screws: Random screws per object (10 in the paper's).
        tasks: Which of ``random``, ``pivot``, ``pour``, ``screw`` to run.
        task_trials: Executed trials per task (pivot, pour, screw).
        seed: Seed of placements and screws.
        views: Camera viewpoints per capture (1 to 3).
        voxel: Voxel edge of the cloud sent to the service, metres.
        baseline: Also execute the task-agnostic baseline on every executed trial.
        execute_random: Execute the random-screw trials as well (a lift and a 60 degree turn).
        max_poses: Poses asked of the service for our grasp.
    """

    objects: int = 40
    screws: int = 10
    tasks: tuple[str, ...] = ("random", "pivot", "pour", "screw")
    task_trials: int = 20
    seed: int = 0
    views: int = 3
    voxel: float = 0.003
    baseline: bool = True
    execute_random: bool = False
    max_poses: int = 50


@dataclass(frozen=True)
class TrialRecord:
    """One trial of the study.

    Attributes:
        trial_id: The trial file's id.
        object: Object name.
        task: Task name.
        points: Points sent to the service.
        plan_ms: Round trip of the plan request, milliseconds.
        ours: Outcome with our top feasible pose (None when not executed).
        baseline: Outcome with the baseline pose (None when not executed).
        ours_rank: Rank of the executed pose among the service's (None when none was feasible).
        widened: The region had no feasible pose and the executed one came from the widened plan.
        error: Why the trial could not be planned, if so.
    """

    trial_id: str
    object: str
    task: str
    points: int
    plan_ms: float
    ours: dict[str, Any] | None = None
    baseline: dict[str, Any] | None = None
    ours_rank: int | None = None
    error: str | None = None
    widened: bool = False


@dataclass(frozen=True)
class StudySummary:
    """Success per task for ours and the baseline.

    Attributes:
        trials: Trial files written.
        executed: Trials executed.
        by_task: ``{task: {"trials", "ours_success", "baseline_success", "ours_rate", "baseline_rate"}}``.
        by_object: The same per ``object/task``.
        wall_s: Seconds.
        renderer: ``egl`` or ``tiny``.
        records: Every trial.
    """

    trials: int
    executed: int
    by_task: dict[str, dict[str, Any]]
    by_object: dict[str, dict[str, Any]]
    wall_s: float
    renderer: str
    records: list[TrialRecord] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (``summary.json``)."""
        return asdict(self)


def _feasible_outcome(reason: str, task: Task) -> Outcome:
    return Outcome(False, "plan", reason, float(np.degrees(task.angle)))


class Study:
    """Runs a study against a service through ``client``, writing into ``out``.

    Args:
        client: The service's client (HTTP or gRPC).
        out: Output directory (``trials/``, ``summary.json``, ``summary.md``).
        config: What to run.
        recording: A Rerun recording to log every trial into, if any.
        progress: Called with a line per finished trial.
    """

    def __init__(
        self,
        client: PlanClient,
        out: str | Path,
        config: StudyConfig | None = None,
        *,
        recording: StudyRecording | None = None,
        progress: Callable[[str], None] | None = None,
    ) -> None:
        self.client = client
        self.out = Path(out)
        self.config = config or StudyConfig()
        self.recording = recording
        self.progress = progress or (lambda line: None)
        self.rng = np.random.default_rng(self.config.seed)

    # --- one object on the table -------------------------------------------------------------
    def _place(self, scene: Scene, robot: PandaRobot, spec: ObjectSpec) -> PartialCloud:
        robot.reset_home()
        if scene.object_id is not None:
            scene.remove_object()
        x = DEFAULT_OBJECT_XY[0] + float(self.rng.uniform(-0.04, 0.04))
        y = DEFAULT_OBJECT_XY[1] + float(self.rng.uniform(-0.08, 0.08))
        scene.spawn(spec, (x, y), float(self.rng.uniform(-np.pi, np.pi)))
        cloud = capture_object_cloud(
            scene, robot, n_views=self.config.views, voxel=self.config.voxel, teleport=True, seed=self.config.seed
        )
        return replace(cloud, points=remove_outliers(cloud.points))

    def _plan(self, cloud: PartialCloud, task: Task, **options: Any) -> tuple[PlanResult, float]:
        start = time.perf_counter()
        plan = self.client.plan(
            cloud.points,
            screw_axis=task.axis,
            screw_point=task.point,
            env_contacts=task.env_contacts,
            **options,
        )
        return plan, (time.perf_counter() - start) * 1e3

    def _execute(
        self, scene: Scene, robot: PandaRobot, task: Task, plan: PlanResult, order: list[int]
    ) -> tuple[Outcome, int | None]:
        candidates = [(plan.poses[i].matrix, plan.poses[i].pregrasp_matrix) for i in order]
        chosen = first_feasible(robot, candidates, task)
        if chosen is None:
            return _feasible_outcome(f"none of the {len(order)} poses is reachable through the task", task), None
        index, hover_q = chosen
        pose = plan.poses[order[index]]
        return execute_task(scene, robot, pose.matrix, pose.pregrasp_matrix, pose.width, task, hover_q), pose.rank

    def _trial(
        self,
        scene: Scene,
        robot: PandaRobot,
        spec: ObjectSpec,
        cloud: PartialCloud,
        task: Task,
        trial_id: str,
        execute: bool,
    ) -> TrialRecord:
        try:
            plan, plan_ms = self._plan(cloud, task, max_poses=self.config.max_poses)
        except GraspServiceError as exc:
            self._write(trial_id, spec, cloud, task, None, {"error": exc.code, "message": exc.message})
            return TrialRecord(
                trial_id, spec.name, task.name, len(cloud.points), 0.0, error=f"{exc.code}: {exc.message}"
            )
        ours = base = None
        rank = None
        grasp = None
        widened = False
        if execute:
            state = scene.save_state()
            q_home = robot.joint_positions()
            executed = plan
            outcome, rank = self._execute(scene, robot, task, plan, list(range(len(plan.poses))))
            if rank is None:  # nothing in the region can follow the task: widen the region once
                try:
                    executed, _ = self._plan(cloud, task, max_poses=100, threshold=WIDE_THRESHOLD)
                    outcome, rank = self._execute(scene, robot, task, executed, list(range(len(executed.poses))))
                    widened = True
                except GraspServiceError:
                    pass
            ours = outcome.to_dict()
            if rank is not None:
                grasp = executed.poses[rank - 1].matrix
            if self.config.baseline:
                scene.restore_state(state)
                robot.set_joint_positions(q_home, opening=0.08)
                try:
                    wide, _ = self._plan(cloud, task, max_poses=200, threshold=1e-3)
                    dist = [float(np.linalg.norm(p.position - wide.box_center)) for p in wide.poses]
                    outcome_b, _ = self._execute(
                        scene, robot, task, wide, [int(i) for i in np.argsort(dist, kind="stable")]
                    )
                except GraspServiceError as exc:
                    outcome_b = _feasible_outcome(f"{exc.code}: {exc.message}", task)
                base = outcome_b.to_dict()
            scene.restore_state(state)
            robot.set_joint_positions(q_home, opening=0.08)
        meta: dict[str, Any] = {"plan_ms": plan_ms, "renderer": scene.renderer, "views": len(cloud.views)}
        if ours is not None:
            meta.update(success=bool(ours["success"]), outcome=ours, pose_rank=rank, region_widened=widened)
        if base is not None:
            meta.update(baseline_success=bool(base["success"]), baseline_outcome=base)
        self._write(trial_id, spec, cloud, task, plan, meta)
        if self.recording is not None:
            self.recording.trial(trial_id, cloud, task, plan.region_indices, plan.region_scores, grasp, ours)
        return TrialRecord(
            trial_id, spec.name, task.name, len(cloud.points), plan_ms, ours, base, rank, widened=widened
        )

    def _write(
        self,
        trial_id: str,
        spec: ObjectSpec,
        cloud: PartialCloud,
        task: Task,
        plan: PlanResult | None,
        meta: dict[str, Any],
    ) -> None:
        doc = make_trial(
            trial_id=trial_id,
            points=cloud.points,
            screw_axis=task.axis,
            screw_point=task.point,
            env_contacts=task.env_contacts,
            object_name=spec.name,
            task=task.name,
            seed=self.config.seed,
            response=None if plan is None else plan.raw,
            meta=meta,
        )
        write_trial(self.out / "trials" / f"{trial_id}.json", doc)

    # --- the whole study ---------------------------------------------------------------------
    def run(self) -> StudySummary:
        """Run every trial of the configuration and write the summary."""
        cfg = self.config
        start = time.perf_counter()
        records: list[TrialRecord] = []
        with Scene() as scene:
            robot = PandaRobot(scene)
            if "random" in cfg.tasks and cfg.screws > 0:
                for spec in study_objects(cfg.objects):
                    cloud = self._place(scene, robot, spec)
                    for j in range(cfg.screws):
                        task = make_task("random", cloud.points, table_z=scene.table_height, rng=self.rng)
                        rec = self._trial(
                            scene,
                            robot,
                            spec,
                            cloud,
                            task,
                            f"{spec.name}-random-{cfg.seed}-{j:02d}",
                            cfg.execute_random,
                        )
                        records.append(rec)
                        self.progress(_line(rec))
            for name in (t for t in EXECUTED_TASKS if t in cfg.tasks):
                pool = [o for o in study_objects() if eligible(o, name)]
                for i in range(cfg.task_trials):
                    spec = pool[i % len(pool)]
                    cloud = self._place(scene, robot, spec)
                    task = make_task(name, cloud.points, table_z=scene.table_height)
                    rec = self._trial(scene, robot, spec, cloud, task, f"{spec.name}-{name}-{cfg.seed}-{i:02d}", True)
                    records.append(rec)
                    self.progress(_line(rec))
            renderer = scene.renderer
        summary = summarise(records, time.perf_counter() - start, renderer)
        self.out.mkdir(parents=True, exist_ok=True)
        (self.out / "summary.json").write_text(json.dumps(summary.to_dict(), indent=2) + "\n")
        (self.out / "summary.md").write_text(to_markdown(summary))
        return summary


def _line(rec: TrialRecord) -> str:
    if rec.error:
        return f"{rec.trial_id}: {rec.error}"
    if rec.ours is None:
        return f"{rec.trial_id}: planned ({rec.points} points, {rec.plan_ms:.0f} ms)"
    base = "" if rec.baseline is None else f"; baseline {'ok' if rec.baseline['success'] else rec.baseline['stage']}"
    ours = "ok" if rec.ours["success"] else f"{rec.ours['stage']} {rec.ours['reason'][:60]}"
    return f"{rec.trial_id}: ours {ours}{base}"


def _rates(recs: list[TrialRecord]) -> dict[str, Any]:
    ours = [r.ours["success"] for r in recs if r.ours is not None]
    base = [r.baseline["success"] for r in recs if r.baseline is not None]
    return {
        "trials": len(recs),
        "executed": len(ours),
        "ours_success": int(sum(ours)),
        "baseline_success": int(sum(base)),
        "ours_rate": sum(ours) / len(ours) if ours else None,
        "baseline_rate": sum(base) / len(base) if base else None,
        "plan_errors": sum(1 for r in recs if r.error),
    }


def summarise(records: list[TrialRecord], wall_s: float, renderer: str) -> StudySummary:
    """Success per task and per object/task of a list of trials."""
    by_task: dict[str, list[TrialRecord]] = defaultdict(list)
    by_object: dict[str, list[TrialRecord]] = defaultdict(list)
    for r in records:
        by_task[r.task].append(r)
        by_object[f"{r.object}/{r.task}"].append(r)
    return StudySummary(
        trials=len(records),
        executed=sum(1 for r in records if r.ours is not None),
        by_task={k: _rates(v) for k, v in sorted(by_task.items())},
        by_object={k: _rates(v) for k, v in sorted(by_object.items())},
        wall_s=wall_s,
        renderer=renderer,
        records=records,
    )


def to_markdown(summary: StudySummary) -> str:
    """Success per task (ours and the baseline) as Markdown."""
    lines = [
        "# Study summary",
        "",
        f"{summary.trials} trials, {summary.executed} executed, {summary.wall_s:.0f} s, renderer {summary.renderer}.",
        "",
        "| task | trials | executed | ours | baseline (nearest the centre) | plan errors |",
        "| --- | ---: | ---: | ---: | ---: | ---: |",
    ]
    for task, r in summary.by_task.items():
        ours = f"{r['ours_success']}/{r['executed']}" if r["executed"] else "–"
        base = f"{r['baseline_success']}/{r['executed']}" if r["baseline_rate"] is not None else "–"
        lines.append(f"| {task} | {r['trials']} | {r['executed']} | {ours} | {base} | {r['plan_errors']} |")
    failures = [r for r in summary.records if r.ours is not None and not r.ours["success"]]
    if failures:
        lines += ["", "## Failures (ours)", "", "| trial | stage | reason |", "| --- | --- | --- |"]
        lines += [f"| {r.trial_id} | {r.ours['stage']} | {r.ours['reason'][:120]} |" for r in failures if r.ours]
    return "\n".join(lines) + "\n"
