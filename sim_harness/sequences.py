"""Tasks as sequences of screw motions, executed segment by segment, with regrasps (issue #14).

A sequence task is a list of segments built on the object's box as it stands (the screws as at the
start, base frame; :func:`sequence_segments`):

* ``pivot_pour``: the pivot of :func:`~sim_harness.tasks.make_task` (30 degrees about the bottom
  edge nearer the robot, the edge's ends on the table), then the pour (lift 5 cm, 90 degrees about
  the long axis 2 cm above the top) as that axis stands after the pivot;
* ``pour_return``: the pour, then the same screw back (-90 degrees, no lift);
* ``tumble``: the pivot, the pivot back down (-30 degrees), then the pivot about the opposite
  bottom edge: a sequence whose last segment wants the other end of the box, so the planner
  regrasps before it.

The service plans the whole sequence (``screws``; every later screw given as at the start, each
segment's table contacts where they are at its start). The harness executes the first grasp over
its run of segments: the planned grasp, the first segment as a task (:func:`execute_task`), then
each later one with the object in the hand (:func:`execute_segment`), every screw moved with the
object by the motions commanded so far (lifts included). Where the plan regrasps, the object is
lowered by the run's lifts and released, the hand backs off, the object settles, the sensor
captures it again, and the rest of the sequence is rebuilt on its new box and planned afresh. The
trial succeeds when every segment does (each by :mod:`sim_harness.execute`'s criteria).
"""

from __future__ import annotations

import contextlib
import json
import math
import time
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from screwgrasp_client import GraspServiceError, PlanResult

from screwmetric.errors import ScrewGraspError
from screwmetric.geometry.obb import OrientedBox
from screwmetric.geometry.screw import screw_transform
from sim_harness.errors import UnreachablePoseError
from sim_harness.execute import WIDE_PLAN, Outcome, execute_segment, execute_task, first_feasible
from sim_harness.motion import screw_motion_poses
from sim_harness.objects import ObjectSpec
from sim_harness.panda import MAX_OPENING
from sim_harness.robot import PandaRobot
from sim_harness.scene import Scene
from sim_harness.summary import TrialRecord
from sim_harness.tasks import Task, make_task

if TYPE_CHECKING:
    from sim_harness.study import Study

Matrix = NDArray[np.float64]

SEQUENCE_TASKS = ("pivot_pour", "pour_return", "tumble")
#: How far the hand backs off along its approach after releasing the object, metres.
RETREAT = 0.10
#: An object whose up axis leans more than this from the vertical at a regrasp is turned back down.
TILT_DEG = 10.0
#: Simulation steps the released object is given to settle before the next capture.
SETTLE_STEPS = 240


def eligible(spec: ObjectSpec, name: str) -> bool:
    """Sequences with a pivot for boxes (as the pivot task), the pour and return for tall boxes and cylinders."""
    height = spec.extents[2]
    if name in ("pivot_pour", "tumble"):
        return spec.kind == "box" and height >= 0.09
    return spec.kind in ("box", "cylinder") and height >= 0.09


def sequence_segments(name: str, box: OrientedBox) -> list[Task]:
    """The segments of sequence task ``name`` on ``box`` (base frame, screws as at the start)."""
    pivot, pour = make_task("pivot", box), make_task("pour", box)
    if name == "pivot_pour":
        return [pivot, pour]
    if name == "pour_return":
        return [pour, replace(pour, angle=-pour.angle, lift=0.0)]
    if name == "tumble":
        side = -1 if float(box.rotation[:2, 0] @ box.center[:2]) > 0 else 1  # make_task's near end
        far = make_task("pivot", box, side=-side)
        return [pivot, replace(pivot, angle=-pivot.angle), far]
    raise ValueError(f"unknown sequence task {name!r}")


def _turn(task: Task) -> Matrix:
    """The motion of one segment: its lift, then its turn about the lifted screw (base frame)."""
    lift = np.eye(4)
    lift[2, 3] = task.lift
    return screw_transform(task.axis, task.lifted_point(), task.angle) @ lift


def moved(task: Task, motion: Matrix) -> Task:
    """``task`` with its screw and table contacts carried by ``motion`` (the object's so far).

    The contacts' points are the object's edge, carried with it; their normals are the table's,
    which does not turn with the object.
    """
    rot, shift = motion[:3, :3], motion[:3, 3]
    points = task.env_points @ rot.T + shift
    return replace(task, axis=rot @ task.axis, point=rot @ task.point + shift, env_points=points)


def carried(run: list[Task]) -> list[Task]:
    """The segments of one grasp's run as the hand drives them: each later one :func:`moved` by the turns before it."""
    out, motion = [], np.eye(4)
    for seg in run:
        out.append(moved(seg, motion))
        motion = _turn(out[-1]) @ motion
    return out


def planned_screws(segments: list[Task]) -> list[dict[str, Any]]:
    """The ``screws`` of a plan request: each screw as at the start, table contacts at its segment's start.

    The planner's motions are the turns alone (a lift is a translation the metric does not see);
    the table contacts of a later segment are where the turns so far put the object's edge on the
    table, their normals the table's (:func:`moved`).
    """
    out, motion = [], np.eye(4)
    for seg in segments:
        here = moved(seg, motion)
        env = list(zip(here.env_points, here.env_normals, strict=True))
        out.append({"axis": seg.axis, "point": seg.point, "angle": seg.angle, "env_contacts": env})
        motion = motion @ screw_transform(seg.axis, seg.point, seg.angle)
    return out


def turn_request(task: Task, segments: int) -> dict[str, Any]:
    """What a plan or score request says of ``task``: its turn, or the bare screw.

    ``segments >= 1`` and a turn: ``screws``, the turn as that many equal segments
    (:func:`planned_screws`), so the service scores the grasp along the turn (gravity turned in the
    object's frame: :func:`service.planner.sequence.turn_motions`'s samples); otherwise the screw
    and its table contacts, which the service scores where the turn starts.
    """
    if segments < 1 or not task.angle:
        return {"screw_axis": task.axis, "screw_point": task.point, "env_contacts": task.env_contacts}
    return {"screws": planned_screws([replace(task, angle=task.angle / segments)] * segments)}


def _release(scene: Scene, robot: PandaRobot, lifted: float, last: Task) -> None:
    """Set the object down stably for the next grasp, open the hand, back off, let it settle.

    A run that ends with the object tilted on a table edge (a pivot, ``last`` with table contacts)
    is turned back down about that edge first, so that the object rests on its base again rather
    than falling; otherwise the object is lowered by the run's lifts. Where the arm cannot make a
    straight move, the hand opens where it is (the object drops at most the run's lifts); where it
    cannot back off, it stays open there until the next capture moves it away.
    """
    up = scene.object_pose()[:3, 2]
    tilted = math.degrees(math.acos(min(1.0, abs(float(up[2]))))) > TILT_DEG
    if tilted and last.env_points.size:
        with contextlib.suppress(UnreachablePoseError):
            robot.follow_poses(
                screw_motion_poses(robot.tcp_pose(), last.axis, last.lifted_point(), -last.angle, steps=10)[1:],
                max_velocity=0.3,
            )
    elif lifted > 0:
        down = robot.tcp_pose()
        down[2, 3] -= lifted
        with contextlib.suppress(UnreachablePoseError):
            robot.move_linear(down, max_velocity=0.2)
    robot.open_gripper(MAX_OPENING)
    back = robot.tcp_pose()
    back[:3, 3] -= RETREAT * back[:3, 2]
    with contextlib.suppress(UnreachablePoseError):
        robot.move_linear(back, max_velocity=0.3)
    robot.hold(SETTLE_STEPS)


def run_sequence(
    scene: Scene,
    robot: PandaRobot,
    name: str,
    box: OrientedBox,
    plan: Callable[[list[Task], bool], PlanResult],
    capture: Callable[[], OrientedBox],
) -> tuple[dict[str, Any], PlanResult | None]:
    """Plan and execute sequence task ``name`` from the object's current ``box``.

    Args:
        scene: The scene, the object spawned and settled.
        robot: Its Panda.
        name: One of :data:`SEQUENCE_TASKS`.
        box: The object's box as it stands (the segments are built on it).
        plan: Plans segments (base frame, as at the start) on the latest capture, through the
            service; its flag asks for the wider region (as the single tasks widen it once when no
            pose of the default region is feasible).
        capture: Captures the object where it now lies (the cloud ``plan`` uses next) and returns its box.

    Returns:
        The trial's outcome (``success``, ``stage``, ``reason``, ``segments``: one outcome each,
        ``regrasps_planned`` by the first plan, ``regrasps``: executed) and the first plan.
    """
    segments = sequence_segments(name, box)
    outcomes: list[dict[str, Any]] = []
    first_plan: PlanResult | None = None
    regrasps = 0
    done = 0
    while done < len(segments):
        rest = segments[done:]
        chosen = None
        for wide in (False, True):
            try:
                result = plan(rest, wide)
            except GraspServiceError as exc:
                return _failed(outcomes, "plan", f"{exc.code}: {exc.message}", first_plan, regrasps), first_plan
            first_plan = first_plan or result
            assert result.sequence is not None
            grasp = result.sequence.grasps[0]
            run = rest[: grasp.last + 1]
            tasks = carried(run)
            candidates = [(p.matrix, p.pregrasp_matrix) for p in grasp.poses]
            chosen = first_feasible(robot, candidates, tasks[0], then=tasks[1:])
            if chosen is not None:
                break
        if chosen is None:
            reason = f"none of the {len(candidates)} poses of the grasp for segment {done} is reachable"
            return _failed(outcomes, "plan", reason, first_plan, regrasps), first_plan
        pose = grasp.poses[chosen.index]
        outcome = execute_task(scene, robot, chosen.grasp, chosen.pregrasp, pose.width, tasks[0], chosen.hover_q)
        outcome = replace(outcome, twin=chosen.twin)
        outcomes.append(outcome.to_dict())
        lifted, last = tasks[0].lift, tasks[0]
        for seg in tasks[1:]:
            if not outcome.success:
                break
            last = seg
            outcome = execute_segment(scene, robot, seg)
            outcomes.append(outcome.to_dict())
            lifted += seg.lift
        if not outcome.success:
            return _failed(outcomes, outcome.stage, outcome.reason, first_plan, regrasps), first_plan
        done += len(run)
        if done < len(segments):  # set it down, look again, plan the rest on the box it now has
            _release(scene, robot, lifted, last)
            robot.reset_home()
            try:  # the released object may have rolled out of the cameras' reach, or off the table
                box = capture()
            except ScrewGraspError as exc:
                return _failed(
                    outcomes, "regrasp", f"capturing it again: {exc.message}", first_plan, regrasps
                ), first_plan
            segments = segments[:done] + sequence_segments(name, box)[done:]
            regrasps += 1
    return {
        "success": True,
        "stage": "done",
        "reason": "",
        "segments": outcomes,
        "regrasps_planned": _planned(first_plan),
        "regrasps": regrasps,
        "commanded_deg": sum(abs(math.degrees(s.angle)) for s in segments),
    }, first_plan


def sequence_trial(study: Study, scene: Scene, robot: PandaRobot, spec: ObjectSpec, name: str, i: int) -> TrialRecord:
    """One sequence task (:mod:`sim_harness.sequences`); its outcome goes to ``sequences/ID.json``."""
    trial_id = f"{spec.name}-{name}-{study.config.seed}-{i:02d}"
    study.begin_trial(robot, trial_id)
    cloud, box = study._place(scene, robot, spec)
    latest, plan_ms = [cloud], []

    def plan(segments: list[Task], wide: bool) -> PlanResult:
        start = time.perf_counter()
        region = dict(WIDE_PLAN) if wide else {"max_poses": 50}
        result = study.client.plan(
            latest[-1].points, screws=planned_screws(segments), rerank=study.config.rerank, **region
        )
        plan_ms.append((time.perf_counter() - start) * 1e3)
        return result

    def capture() -> OrientedBox:
        cloud, box = study.capture(scene, robot)
        latest.append(cloud)
        return box

    outcome, _ = run_sequence(scene, robot, name, box, plan, capture)
    path = study.out / "sequences" / f"{trial_id}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"trial_id": trial_id, "object": spec.name, "task": name, "outcome": outcome}))
    rec = TrialRecord(trial_id, spec.name, name, len(cloud.points), float(sum(plan_ms)), outcome)
    study.progress(f"{trial_id}: ours {outcome_line(outcome)}")
    return rec


def _planned(plan: PlanResult | None) -> int | None:
    return None if plan is None or plan.sequence is None else plan.sequence.regrasps


def _failed(
    outcomes: list[dict[str, Any]], stage: str, reason: str, plan: PlanResult | None, regrasps: int
) -> dict[str, Any]:
    segment = len(outcomes) - (1 if outcomes and not outcomes[-1]["success"] else 0)
    return {
        "success": False,
        "stage": stage,
        "reason": f"segment {segment}: {reason}",
        "segments": outcomes,
        "regrasps_planned": _planned(plan),
        "regrasps": regrasps,
    }


def outcome_line(outcome: dict[str, Any]) -> str:
    """A short line about a sequence trial's outcome (the study's progress output)."""
    head = "ok" if outcome["success"] else f"{outcome['stage']} {outcome['reason'][:60]}"
    return f"{head}; regrasps {outcome['regrasps']} (planned {outcome['regrasps_planned']})"


__all__ = [
    "SEQUENCE_TASKS",
    "Outcome",
    "eligible",
    "moved",
    "planned_screws",
    "run_sequence",
    "sequence_trial",
    "turn_request",
]
