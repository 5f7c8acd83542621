"""The simulated study: the harness as a client of the service, trial files for the FGE worker.

For each object (:func:`study_objects`, a fixed interleaving of the catalogue's boxes,
cylinders and models):

* **random screws** (the paper's 400-trial protocol, ``--screws`` per object): one capture, then
  for each screw a plan through the client and a trial file (executed only with
  ``execute_random``);
* **tasks** (``pivot``, ``pour``, ``screw``; ``task_trials`` each, cycling over the eligible
  objects with a new placement every time): capture, plan, pick the best-ranked pose that
  :func:`~sim_harness.execute.feasible` passes (when none of the region's poses does, plan once
  more with the region widened to :data:`WIDE_THRESHOLD`, and when none of those does either, try
  every pose of :data:`~sim_harness.execute.WIDEST_PLAN` in the plan's order), execute and measure
  (:func:`~sim_harness.execute.execute_task`); then put the world back and do the same with the
  task-agnostic baseline — the feasible pose nearest the box centre among every pose of
  :data:`~sim_harness.execute.WIDEST_PLAN` (threshold 0.001, up to 200 poses);
* **loaded tasks** (:mod:`sim_harness.loaded_tasks`): the same with the object carrying its load,
  our plan told of it, and the top-down baseline (:mod:`sim_harness.baselines`) as well;
* the **re-rank arms** (``StudyConfig.arms``, :mod:`sim_harness.rescore_arms`) on any executed trial.

What the service gets is what a robot would send: each capture goes through the depth sensor
model ``StudyConfig.sensor`` (``d415`` by default, :mod:`sim_harness.sensor`), and the merged
cloud is only decimated to one measured point per voxel; the harness removes no outliers (that is
the service's job). The tasks, on the other hand, are the experimenter's: they are specified on
the object's true box (:func:`~sim_harness.ground_truth.true_object_box`, from the simulator's
pose and the object's geometry), the same for ours and the baseline, so that the harness does no
perception of its own and a noisy cloud cannot move the task.

Each trial draws from its own random streams (:mod:`sim_harness.streams`, :meth:`Study.begin_trial`).

Every trial writes ``OUT/trials/<trial_id>.json`` (format ``screwgrasp.trial``; ``meta`` holds the
outcomes, ``meta.success`` ours, ``meta.sensor`` the sensor model). ``OUT/summary.json`` and
``OUT/summary.md`` give success per task and object for both (:mod:`sim_harness.summary`).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike
from screwgrasp_client import GraspServiceError, PlanResult
from screwgrasp_client.trials import make_trial, write_trial

from screwmetric.errors import ScrewGraspError
from screwmetric.geometry.obb import OrientedBox
from sim_harness.baselines import baseline_order
from sim_harness.camera import CameraConfig
from sim_harness.capture import PartialCloud, capture_object_cloud
from sim_harness.execute import WIDE_PLAN, WIDE_THRESHOLD, WIDEST_PLAN, Outcome, execute_task, first_feasible
from sim_harness.ground_truth import true_object_box
from sim_harness.loaded_tasks import LOADED_TASKS, hand_contact, loaded_task
from sim_harness.loaded_tasks import eligible as loaded_eligible
from sim_harness.objects import ObjectSpec
from sim_harness.panda import MAX_OPENING
from sim_harness.recording import StudyRecording
from sim_harness.rescore_arms import ArmResults, RescoreArms, baseline_arms, sized_for
from sim_harness.robot import PandaRobot
from sim_harness.scene import DEFAULT_OBJECT_XY, SETTLE_STEPS, Scene
from sim_harness.sensor import sensor_model
from sim_harness.sequences import SEQUENCE_TASKS, sequence_trial
from sim_harness.sequences import eligible as sequence_eligible
from sim_harness.streams import ik_seed, trial_streams
from sim_harness.study_config import EXECUTED_TASKS, StudyConfig, study_objects
from sim_harness.summary import StudySummary, TrialRecord, progress_line, summarise, to_markdown
from sim_harness.tasks import Task, make_task

__all__ = [
    "EXECUTED_TASKS",
    "LOADED_TASKS",
    "WIDE_THRESHOLD",
    "PlanClient",
    "Study",
    "StudyConfig",
    "StudySummary",
    "TrialRecord",
    "eligible",
    "study_objects",
    "summarise",
    "to_markdown",
]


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
        include: Sequence[str] | None = None,
        rerank: int | None = None,
        screws: Any = None,
        load: Any = None,
        contact: Any = None,
    ) -> PlanResult:
        """Plan grasps of a cloud for a task screw (or a sequence: ``screws``)."""
        ...


def eligible(spec: ObjectSpec, task: str, kinds: tuple[str, ...] | None = None) -> bool:
    """Whether ``task`` suits an object: pivots boxes, pours and screws tall ones, loads containers; or by kinds."""
    if kinds is not None:
        return spec.kind in kinds and sized_for(spec, task)
    if task in LOADED_TASKS:
        return loaded_eligible(spec, task)
    height = spec.extents[2]
    if task == "pivot":
        return spec.kind == "box" and height >= 0.07
    if task == "pour":
        return spec.kind in ("box", "cylinder") and height >= 0.09
    if task == "screw":
        return spec.kind in ("box", "cylinder") and height >= 0.06
    return True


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
        self.camera = CameraConfig(sensor=sensor_model(self.config.sensor))
        self.rng, self.sensor_rng = trial_streams(self.config.seed, "")
        cfg = self.config
        self.arms = RescoreArms(client, cfg.arms or (), cfg.seed, turn_segments=cfg.turn_segments)

    def begin_trial(self, robot: PandaRobot, trial_id: str) -> None:
        """Give trial ``trial_id`` its own streams (:func:`trial_streams`) and the IK its own restarts."""
        self.rng, self.sensor_rng = trial_streams(self.config.seed, trial_id)
        robot.reseed(ik_seed(self.config.seed, trial_id))

    # --- one object on the table -------------------------------------------------------------
    def _spawn(self, scene: Scene, robot: PandaRobot, spec: ObjectSpec) -> None:
        """Put ``spec`` on the table at a random placement near the default position."""
        robot.reset_home()
        if scene.object_id is not None:
            scene.remove_object()
        x = DEFAULT_OBJECT_XY[0] + float(self.rng.uniform(-0.04, 0.04))
        y = DEFAULT_OBJECT_XY[1] + float(self.rng.uniform(-0.08, 0.08))
        scene.spawn(spec, (x, y), float(self.rng.uniform(-np.pi, np.pi)))

    def _place(self, scene: Scene, robot: PandaRobot, spec: ObjectSpec) -> tuple[PartialCloud, OrientedBox]:
        """Put ``spec`` on the table, capture it through the sensor; the cloud and the true box."""
        self._spawn(scene, robot, spec)
        return self.capture(scene, robot)

    def _place_task(
        self, scene: Scene, robot: PandaRobot, spec: ObjectSpec, name: str
    ) -> tuple[PartialCloud, Task, dict[str, Any] | None]:
        """Place ``spec`` for executed task ``name``: the cloud, the task on the true box, the plan's load.

        A loaded task's load (:mod:`sim_harness.loaded_tasks`) is set on the object as it is placed,
        and the object settles under it before the capture; the plan is told the load and the hand's
        contact model (``{"load", "contact"}``, :func:`~sim_harness.loaded_tasks.hand_contact`).
        """
        if name not in LOADED_TASKS:
            cloud, box = self._place(scene, robot, spec)
            return cloud, make_task(name, box), None
        self._spawn(scene, robot, spec)
        end = 1 if self.rng.uniform() < 0.5 else -1
        _, scene.object_load = loaded_task(name, true_object_box(scene), scene.object_pose(), end, spec.mass)
        scene.step(SETTLE_STEPS)  # the contents' weight on the object as it lies
        cloud, box = self.capture(scene, robot)
        task, scene.object_load = loaded_task(name, box, scene.object_pose(), end, spec.mass)
        told = {"load": scene.object_load.request_load(scene.object_pose(), spec.mass), "contact": hand_contact(spec)}
        return cloud, task, told

    def capture(self, scene: Scene, robot: PandaRobot) -> tuple[PartialCloud, OrientedBox]:
        """The object where it lies, through the sensor: the cloud and the true box."""
        cloud = capture_object_cloud(
            scene,
            robot,
            n_views=self.config.views,
            voxel=self.config.voxel,
            config=self.camera,
            teleport=True,
            rng=self.sensor_rng,
        )
        return cloud, true_object_box(scene)

    def _plan(self, cloud: PartialCloud, task: Task, *, turn: bool = False, **options: Any) -> tuple[PlanResult, float]:
        """Plan ``task``; with ``turn`` (our executed grasp) its turn as ``turn_segments`` ``screws``."""
        from sim_harness.sequences import turn_request  # it imports this module

        start = time.perf_counter()
        if self.config.rerank is not None:
            options.setdefault("rerank", self.config.rerank)
        options.update(turn_request(task, self.config.turn_segments if turn else 0))
        # the recording colours the cloud by the region's scores; the study needs only the poses
        include = ["region_points"] if self.recording is not None else None
        return self.client.plan(cloud.points, include=include, **options), (time.perf_counter() - start) * 1e3

    def _execute(
        self, scene: Scene, robot: PandaRobot, task: Task, plan: PlanResult, order: list[int]
    ) -> tuple[Outcome, int | None]:
        candidates = [(plan.poses[i].matrix, plan.poses[i].pregrasp_matrix) for i in order]
        chosen = first_feasible(robot, candidates, task)
        if chosen is None:
            why = f" ({plan.pose_checks.summary()})" if not order and plan.pose_checks else ""
            return _feasible_outcome(f"none of the {len(order)} poses is reachable through the task{why}", task), None
        pose = plan.poses[order[chosen.index]]
        outcome = execute_task(scene, robot, chosen.grasp, chosen.pregrasp, pose.width, task, chosen.hover_q)
        return replace(outcome, twin=chosen.twin), pose.rank

    def _trial(
        self,
        scene: Scene,
        robot: PandaRobot,
        spec: ObjectSpec,
        cloud: PartialCloud,
        task: Task,
        trial_id: str,
        execute: bool,
        *,
        loaded: dict[str, Any] | None = None,
        baselines: tuple[str, ...] = ("centre",),
    ) -> TrialRecord:
        loaded = loaded or {}
        try:
            plan, plan_ms = self._plan(cloud, task, turn=execute, max_poses=self.config.max_poses, **loaded)
        except GraspServiceError as exc:
            failed = {"error": exc.code, "message": exc.message, "sensor": self.config.sensor}
            self._write(trial_id, spec, cloud, task, None, failed)
            return TrialRecord(
                trial_id, spec.name, task.name, len(cloud.points), 0.0, error=f"{exc.code}: {exc.message}"
            )
        ours = base = top_down = rank = grasp = None
        widened, extra = False, ArmResults()
        if execute:
            state, q_home = scene.save_state(), robot.joint_positions()
            executed = plan
            outcome, rank = self._execute(scene, robot, task, plan, list(range(len(plan.poses))))
            for wider in (WIDE_PLAN, WIDEST_PLAN):
                if rank is not None:  # a pose so far can follow the task: no need to widen
                    break
                try:
                    executed, _ = self._plan(cloud, task, turn=True, **wider, **loaded)
                    outcome, rank = self._execute(scene, robot, task, executed, list(range(len(executed.poses))))
                    widened = True
                except GraspServiceError:
                    pass
            ours = outcome.to_dict()
            if rank is not None:
                grasp = executed.poses[rank - 1].matrix
            if self.config.baseline:
                outcomes = {b: self._baseline(scene, robot, (state, q_home), cloud, task, b) for b in baselines}
                base, top_down = outcomes.get("centre"), outcomes.get("top_down")
                extra = self.arms.run(scene, robot, (state, q_home), cloud, task, trial_id, loaded)
            scene.restore_state(state)
            robot.set_joint_positions(q_home, opening=MAX_OPENING)
        meta: dict[str, Any] = {"plan_ms": plan_ms, "renderer": scene.renderer, "views": len(cloud.views)}
        meta.update(sensor=self.config.sensor, **extra.meta)
        if ours is not None:
            meta.update(success=bool(ours["success"]), outcome=ours, pose_rank=rank, region_widened=widened)
        if base is not None:
            meta.update(baseline_success=bool(base["success"]), baseline_outcome=base)
        if top_down is not None:
            meta.update(top_down_success=bool(top_down["success"]), top_down_outcome=top_down)
        meta.update(loaded)
        self._write(trial_id, spec, cloud, task, plan, meta)
        if self.recording is not None:
            self.recording.trial(trial_id, cloud, task, plan.region_indices, plan.region_scores, grasp, ours)
        return TrialRecord(
            trial_id,
            spec.name,
            task.name,
            len(cloud.points),
            plan_ms,
            ours,
            base,
            rank,
            widened=widened,
            top_down=top_down,
            arms=extra.outcomes,
        )

    def _baseline(
        self,
        scene: Scene,
        robot: PandaRobot,
        start: tuple[int, Any],
        cloud: PartialCloud,
        task: Task,
        name: str,
    ) -> dict[str, Any]:
        """Baseline ``name`` (:mod:`sim_harness.baselines`) from ``start``: a wide plan without the load."""
        state, q_home = start
        scene.restore_state(state)
        robot.set_joint_positions(q_home, opening=MAX_OPENING)
        try:
            wide, _ = self._plan(cloud, task, **WIDEST_PLAN)
            outcome, _ = self._execute(scene, robot, task, wide, baseline_order(name, wide))
        except GraspServiceError as exc:
            outcome = _feasible_outcome(f"{exc.code}: {exc.message}", task)
        return outcome.to_dict()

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
    def executed_trial(
        self, scene: Scene, robot: PandaRobot, spec: ObjectSpec, name: str, trial_id: str
    ) -> TrialRecord:
        """Trial ``trial_id`` of executed or loaded task ``name`` on ``spec``, from its own streams: every arm."""
        self.begin_trial(robot, trial_id)
        try:
            cloud, task, told = self._place_task(scene, robot, spec, name)
        except ScrewGraspError as exc:  # e.g. no view saw the object: this trial fails, not the study
            return TrialRecord(trial_id, spec.name, name, 0, 0.0, error=f"{exc.code}: {exc.message}")
        bases = baseline_arms(self.config.arms, told is not None)
        return self._trial(scene, robot, spec, cloud, task, trial_id, True, loaded=told, baselines=bases)

    def run(self) -> StudySummary:
        """Run every trial of the configuration and write the summary."""
        cfg = self.config
        start = time.perf_counter()
        records: list[TrialRecord] = []
        with Scene() as scene:
            robot = PandaRobot(scene)
            if "random" in cfg.tasks and cfg.screws > 0:
                for spec in study_objects(cfg.objects):
                    self.begin_trial(robot, f"{spec.name}-random-{cfg.seed}")  # one placement, its screws
                    cloud, box = self._place(scene, robot, spec)
                    for j in range(cfg.screws):
                        task = make_task("random", box, rng=self.rng)
                        trial_id = f"{spec.name}-random-{cfg.seed}-{j:02d}"
                        rec = self._trial(scene, robot, spec, cloud, task, trial_id, cfg.execute_random)
                        records.append(rec)
                        self.progress(progress_line(rec))
            for name in (t for t in (*EXECUTED_TASKS, *LOADED_TASKS) if t in cfg.tasks):
                pool = [o for o in study_objects() if eligible(o, name, cfg.object_kinds)]
                for i in range(cfg.task_trials if pool else 0):  # object kinds may leave a task no object
                    spec = pool[i % len(pool)]
                    rec = self.executed_trial(scene, robot, spec, name, f"{spec.name}-{name}-{cfg.seed}-{i:02d}")
                    records.append(rec)
                    self.progress(progress_line(rec))
            for name in (t for t in SEQUENCE_TASKS if t in cfg.tasks):
                pool = [o for o in study_objects() if sequence_eligible(o, name)]
                for i in range(cfg.task_trials):
                    records.append(sequence_trial(self, scene, robot, pool[i % len(pool)], name, i))
            renderer = scene.renderer
        summary = summarise(records, time.perf_counter() - start, renderer, cfg.sensor)
        self.out.mkdir(parents=True, exist_ok=True)
        (self.out / "summary.json").write_text(json.dumps(summary.to_dict(), indent=2) + "\n")
        (self.out / "summary.md").write_text(to_markdown(summary))
        return summary
