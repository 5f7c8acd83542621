"""The re-rank arms (issue #15): a generic generator's grasps, in its own order and in the service's.

On every executed trial (single and loaded tasks), from the same saved world as ours and the
baselines, on the same cloud:

* ``antipodal``: the grasps of the task-agnostic :class:`~sim_harness.antipodal.AntipodalSampler`
  on the trial's cloud (its generator seeded by the study's seed and the trial's id), in the
  sampler's own order; the first that :func:`~sim_harness.execute.first_feasible` passes is
  executed (:func:`~sim_harness.execute.execute_task`, opened to the sampler's opening).
* ``antipodal_scored``: the same grasps re-ranked by the service's ``score`` through the client
  (the task's screw and environment contacts, and on a loaded task the load and the hand's contact
  model, as our plan is told; the sampler's openings as ``widths``), then the first feasible in
  that order. Grasps the service does not list follow in the sampler's order.

So the two arms differ only in the order of one list of candidates: what ``score`` adds to a
generic generator. The objects of issue #15's study (cylinders and the URDF models, whose shape a
box fits badly) are chosen with ``StudyConfig.object_kinds``: every object of those kinds of the
task's size (:func:`sized_for`), whatever today's eligibility says of its kind.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, cast

import numpy as np
from numpy.typing import ArrayLike
from screwgrasp_client import GraspServiceError

from screwmetric.errors import InvalidInputError
from sim_harness.antipodal import AntipodalGrasps, AntipodalSampler
from sim_harness.baselines import BASELINES
from sim_harness.capture import PartialCloud
from sim_harness.execute import Outcome, execute_task, first_feasible
from sim_harness.loaded_tasks import LOADED_TASKS, MIN_FOOTPRINT
from sim_harness.objects import ObjectSpec
from sim_harness.panda import MAX_OPENING, OPENING_CLEARANCE
from sim_harness.robot import PandaRobot
from sim_harness.scene import Scene
from sim_harness.streams import trial_key
from sim_harness.tasks import Task

#: The arms this module runs.
RESCORE_ARMS = ("antipodal", "antipodal_scored")
#: Every arm a study can execute (``StudyConfig.arms``); ``ours`` always runs.
ARMS = ("ours", *BASELINES, *RESCORE_ARMS)
#: Object kinds ``StudyConfig.object_kinds`` may name.
OBJECT_KINDS = ("box", "cylinder", "urdf")
#: Least height of an object for each task when objects are chosen by kind, metres (today's rules).
TASK_HEIGHT = {"pivot": 0.07, "pour": 0.09, "screw": 0.06, "pour_heavy": 0.09, "screw_resist": 0.06}
TASK_HEIGHT["pivot_wall"] = TASK_HEIGHT["pivot"]


class ScoredGraspLike(Protocol):
    """What the arms read of one scored grasp (``screwgrasp_client.ScoredGrasp``)."""

    @property
    def index(self) -> int:
        """Row of the grasp in the request's ``grasps``."""
        ...

    @property
    def rank(self) -> int:
        """Its place in the answer, lower is better (the service counts from 0)."""
        ...

    @property
    def graspable(self) -> bool:
        """The fingers close on the cloud without collision."""
        ...

    @property
    def score(self) -> float | None:
        """The task's normalised score (None where not scored)."""
        ...

    @property
    def reason(self) -> str | None:
        """Why not graspable: ``no_contact``, ``too_wide``, ``collides``, ``below_support``."""
        ...


class ScoreResultLike(Protocol):
    """What the arms read of a ``score`` answer (``screwgrasp_client.ScoreResult``)."""

    @property
    def candidates(self) -> Sequence[ScoredGraspLike]:
        """Every scored grasp, best first."""
        ...

    @property
    def timing_ms(self) -> Mapping[str, float]:
        """The service's timings, milliseconds."""
        ...


class ScoreClient(Protocol):
    """A client that re-scores given grasps (``screwgrasp_client.GraspClient.score``)."""

    def score(
        self,
        points: ArrayLike,
        grasps: ArrayLike,
        *,
        convention: Any = ...,
        screw_axis: Any = None,
        screw_point: Any = None,
        env_contacts: Any = None,
        load: Any = None,
        contact: Any = None,
        widths: Any = None,
    ) -> ScoreResultLike:
        """Score TCP poses ``grasps`` (K, 4, 4) of a cloud ``points`` (N, 3) for a task, base frame."""
        ...


@dataclass(frozen=True)
class ArmResults:
    """The re-rank arms' outcomes on one trial.

    Attributes:
        outcomes: ``{arm: Outcome.to_dict()}`` (the trial record's ``arms``).
        meta: What the trial file's ``meta`` gets: ``{arm}_success``, ``{arm}_outcome`` and
            ``antipodal`` (the sampler's grasps, the score's answer, each arm's pick and time).
    """

    outcomes: dict[str, dict[str, Any]] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)


def sized_for(spec: ObjectSpec, task: str) -> bool:
    """Whether an object is of the size ``task`` needs, whatever its kind (objects chosen by kind).

    The height rules of :func:`sim_harness.study.eligible` (:data:`TASK_HEIGHT`) and, for the
    loaded tasks, the least footprint :data:`~sim_harness.loaded_tasks.MIN_FOOTPRINT`.
    """
    if task in LOADED_TASKS and spec.grasp_width < MIN_FOOTPRINT:
        return False
    return spec.extents[2] >= TASK_HEIGHT.get(task, 0.0)


def baseline_arms(arms: tuple[str, ...] | None, loaded: bool) -> tuple[str, ...]:
    """The baselines to run on a trial: today's (centre; top-down too when ``loaded``) or those ``arms`` names."""
    if arms is None:
        return BASELINES if loaded else ("centre",)
    return tuple(b for b in BASELINES if b in arms)


def scored_order(result: ScoreResultLike, count: int) -> list[int]:
    """Rows of the ``count`` grasps in the service's order (by rank), then those it did not list, as given."""
    ranked = sorted((c for c in result.candidates if 0 <= c.index < count), key=lambda c: c.rank)
    order = list(dict.fromkeys(c.index for c in ranked))
    listed = set(order)
    return order + [i for i in range(count) if i not in listed]


def _failed(reason: str, task: Task) -> Outcome:
    return Outcome(False, "plan", reason, float(np.degrees(task.angle)))


class RescoreArms:
    """Runs the re-rank arms of a study.

    Args:
        client: The study's client; ``antipodal_scored`` needs its ``score`` (:class:`ScoreClient`).
        arms: The study's arms (``StudyConfig.arms``); only :data:`RESCORE_ARMS` among them run here.
        seed: The study's seed (with the trial's id, the sampler's).
        sampler: The grasp sampler.
        turn_segments: ``score`` is sent the task's turn as this many equal segments (scored along
            it), 0 the bare screw (:func:`~sim_harness.sequences.turn_request`).

    Raises:
        InvalidInputError: ``antipodal_scored`` asked of a client without ``score``.
    """

    def __init__(
        self,
        client: object,
        arms: Sequence[str],
        seed: int,
        sampler: AntipodalSampler | None = None,
        *,
        turn_segments: int = 1,
    ) -> None:
        self.arms = tuple(a for a in RESCORE_ARMS if a in arms)
        if "antipodal_scored" in self.arms and not callable(getattr(client, "score", None)):
            raise InvalidInputError(
                "the antipodal_scored arm needs a client with score (GraspClient or GrpcGraspClient); drop it",
                field="arms",
            )
        self.client = client
        self.seed = seed
        self.sampler = sampler or AntipodalSampler()
        self.turn_segments = turn_segments

    def run(
        self,
        scene: Scene,
        robot: PandaRobot,
        start: tuple[int, Any],
        cloud: PartialCloud,
        task: Task,
        trial_id: str,
        loaded: Mapping[str, Any] | None = None,
    ) -> ArmResults:
        """Run the arms on one trial from ``start`` (saved state, home joints); the world is left as the last arm ends.

        Args:
            scene: The study's scene.
            robot: Its Panda.
            start: ``(state id, joint positions)`` of the trial's start.
            cloud: The trial's cloud (base frame), as the service got it.
            task: The trial's task.
            trial_id: The trial's id (seeds the sampler).
            loaded: The plan's ``{"load", "contact"}`` on a loaded task.
        """
        if not self.arms:
            return ArmResults()
        rng = np.random.default_rng([self.seed, trial_key(trial_id)])
        grasps = self.sampler.sample(cloud.points, rng)
        info: dict[str, Any] = {"grasps": len(grasps), "points": grasps.points, "sample_ms": grasps.sample_ms}
        # the sampler's grasps as it listed them (rows), to the micrometre: where an order's grasps lie
        info["T_base_tcp"] = np.round(grasps.T_base_tcp, 6).tolist()
        outcomes: dict[str, dict[str, Any]] = {}
        for arm in self.arms:
            began = time.perf_counter()
            order: list[int] | Outcome = list(range(len(grasps)))
            if not len(grasps):
                order = _failed("the antipodal sampler found no grasp on the cloud", task)
            elif arm == "antipodal_scored":
                order = self._scored(cloud, task, grasps, loaded or {}, info)
            if isinstance(order, Outcome):
                outcome, picked, position = order, None, None
            else:
                outcome, picked = self._execute(scene, robot, start, task, grasps, order)
                position = None if picked is None else order.index(picked) + 1
            outcomes[arm] = outcome.to_dict()
            # executed: the grasp's row in the sampler's list; position: 1-based in the arm's order
            info[arm] = {"executed": picked, "position": position, "wall_s": time.perf_counter() - began}
        meta: dict[str, Any] = {"antipodal": info}
        for arm, out in outcomes.items():
            meta.update({f"{arm}_success": bool(out["success"]), f"{arm}_outcome": out})
        return ArmResults(outcomes, meta)

    def _scored(
        self, cloud: PartialCloud, task: Task, grasps: AntipodalGrasps, loaded: Mapping[str, Any], info: dict[str, Any]
    ) -> list[int] | Outcome:
        """The service's order of ``grasps`` (rows), or the outcome when it refused; its answer goes into ``info``."""
        from sim_harness.sequences import turn_request  # it imports the study, which imports this module

        client = cast(ScoreClient, self.client)
        began = time.perf_counter()
        try:
            result = client.score(
                cloud.points,
                grasps.T_base_tcp,
                convention="screwgrasp",
                widths=grasps.openings,
                **turn_request(task, self.turn_segments),
                **{k: loaded[k] for k in ("load", "contact") if k in loaded},
            )
        except GraspServiceError as exc:
            return _failed(f"{exc.code}: {exc.message}", task)
        info["score_ms"] = (time.perf_counter() - began) * 1e3
        info["service_ms"] = dict(result.timing_ms)
        info["graspable"] = sum(1 for c in result.candidates if c.graspable)
        info["reasons"] = dict(Counter(c.reason for c in result.candidates if not c.graspable and c.reason))
        order = scored_order(result, len(grasps))
        info["scored_order"] = order
        by_index = {c.index: c for c in result.candidates}
        info["scores"] = [_finite(by_index[i].score) if i in by_index else None for i in order]
        return order

    def _execute(
        self,
        scene: Scene,
        robot: PandaRobot,
        start: tuple[int, Any],
        task: Task,
        grasps: AntipodalGrasps,
        order: list[int],
    ) -> tuple[Outcome, int | None]:
        """Execute the first feasible grasp of ``order`` from ``start``; the outcome and the grasp's row."""
        state, q_home = start
        scene.restore_state(state)
        robot.set_joint_positions(q_home, opening=MAX_OPENING)
        candidates = [(grasps.T_base_tcp[i], grasps.T_base_pregrasp[i]) for i in order]
        chosen = first_feasible(robot, candidates, task, twins=False)  # the sampler gives both wrists already
        if chosen is None:
            return _failed(f"none of the {len(order)} antipodal grasps is reachable through the task", task), None
        i = order[chosen.index]
        clear = float(grasps.openings[i]) - OPENING_CLEARANCE  # execute_task opens to this plus the clearance
        return execute_task(scene, robot, chosen.grasp, chosen.pregrasp, clear, task, chosen.hover_q), i


def _finite(value: float | None) -> float | None:
    """``value`` as a JSON number (None for None or a non-finite one)."""
    return None if value is None or not math.isfinite(value) else float(value)
