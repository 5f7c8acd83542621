"""Executing a grasp and its task in the simulation, and measuring whether it worked.

The sequence a robot controller runs with a planned pose: open the hand to the pose's width plus
clearance, a joint-space move to the pre-grasp (checked against the table and the object), a
straight approach to the grasp (checked against the table), close with a force limit, the task's
lift, then the task as a screw motion: the TCP follows ``T(t) = exp([S] angle t) T_grasp`` about
the (lifted) task screw, by IK waypoints every 3 degrees. Success (DESIGN.md section 10's robot
trials, stated here as numbers):

* the object turned about the task axis by at least :data:`SUCCESS_FRACTION` of the commanded angle
  (in its sense: a negative turn for a negative command);
* it was not dropped (both fingers still touch it at the end);
* it slipped in the hand less than :data:`SLIP_POSITION_BOUND` and :data:`SLIP_ANGLE_BOUND`
  (the change of ``T_TCP,object`` from the moment the hand closed to the end).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from screwmetric.geometry.se3 import invert
from sim_harness.errors import UnreachablePoseError
from sim_harness.motion import line_poses, rotation_angle, screw_motion_poses
from sim_harness.panda import MAX_OPENING, OPENING_CLEARANCE, T_TCP_TWIN
from sim_harness.robot import PandaRobot
from sim_harness.scene import Scene
from sim_harness.tasks import Task, turned_angle

Matrix = NDArray[np.float64]

#: Fraction of the commanded turn the object must make.
SUCCESS_FRACTION = 0.8
#: Largest slip of the object in the hand, metres.
SLIP_POSITION_BOUND = 0.02
#: Largest rotational slip of the object in the hand, radians.
SLIP_ANGLE_BOUND = math.radians(15.0)
#: Force limit of each finger when closing, newtons (the Panda hand holds 70 N continuously).
GRASP_FORCE = 40.0
#: Region threshold of the second plan when no pose of the default region (0.7) is feasible.
WIDE_THRESHOLD = 0.3
#: That second plan's options: the region widened to :data:`WIDE_THRESHOLD`, up to 100 poses.
WIDE_PLAN: Mapping[str, Any] = MappingProxyType({"threshold": WIDE_THRESHOLD, "max_poses": 100})
#: The widest plan: every occupied cell (region threshold) and the most poses it lists. The
#: baselines choose from it, and our arm tries it in the plan's order when the second plan gives
#: no feasible pose either, so that no arm gives up while another still has candidates.
WIDEST_PLAN: Mapping[str, Any] = MappingProxyType({"threshold": 1e-3, "max_poses": 200})
#: Degrees between the IK waypoints of a task motion.
WAYPOINT_DEG = 3.0


@dataclass(frozen=True)
class Outcome:
    """What happened when a grasp and its task were executed.

    Attributes:
        success: The task succeeded by the criteria of the module docstring.
        stage: Where it ended: ``done``, ``pregrasp`` (could not reach or collided on the way),
            ``approach`` (hit the table), ``grasp`` (the fingers did not both touch), ``lift``,
            ``task`` (the screw motion left the arm's reach).
        reason: One line for people.
        commanded_deg: The task's angle, degrees.
        turned_deg: How far the object turned about the task axis, degrees.
        dropped: The fingers no longer both touch the object at the end.
        slip_mm: Translation of the object in the hand, millimetres.
        slip_deg: Rotation of the object in the hand, degrees.
        twin: The wrist drove the planned pose's twin (:class:`FeasibleGrasp`), set by the caller
            that chose it.
    """

    success: bool
    stage: str
    reason: str
    commanded_deg: float
    turned_deg: float = 0.0
    dropped: bool = False
    slip_mm: float = 0.0
    slip_deg: float = 0.0
    twin: bool = False

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (stored in trial files' ``meta``)."""
        return asdict(self)


def _task_poses(start: Matrix, task: Task) -> list[Matrix]:
    steps = max(2, math.ceil(abs(math.degrees(task.angle)) / WAYPOINT_DEG))  # either sense of turn
    return screw_motion_poses(start, task.axis, task.lifted_point(), task.angle, steps=steps)


def _follow(
    robot: PandaRobot, poses: Sequence[Matrix], q: NDArray[np.float64], max_joint_step: float, first_may_jump: bool
) -> list[NDArray[np.float64]] | None:
    """:meth:`~sim_harness.robot.PandaRobot.ik_path` from ``q``, or None where the arm cannot follow ``poses``."""
    try:
        return robot.ik_path(poses, q, max_joint_step=max_joint_step, first_may_jump=first_may_jump)
    except UnreachablePoseError:
        return None


def feasible(
    robot: PandaRobot,
    grasp: ArrayLike,
    pregrasp: ArrayLike,
    task: Task,
    max_joint_step: float = 0.5,
    *,
    then: Sequence[Task] = (),
) -> NDArray[np.float64] | None:
    """Whether IK follows every waypoint :func:`execute_task` drives through, from the hover pose to the turn's end.

    The check a controller makes before it moves: the hover pose, the straight descent to the
    pre-grasp and the straight approach to the grasp (each waypoint of ``move_linear``'s lines,
    :func:`~sim_harness.motion.line_poses`), the lift and the whole task motion, then each segment
    of ``then`` that the same grasp carries on (:func:`execute_segment`: its lift and its turn, from
    where the one before ends), each IK seeded with the previous answer (so the arm stays on one
    branch); the joint-space path to the hover pose and the descent's configurations checked
    statically against the table and the object, and the lifts' and the turns' against the table
    (every :data:`COLLISION_STRIDE`-th and the last; the fingers, which will touch the object,
    aside). The robot's state is unchanged.

    Args:
        robot: The arm, where it stands now (the joint-space move to the hover pose starts here).
        grasp: TCP pose of the grasp, base frame, shape (4, 4).
        pregrasp: TCP pose before the approach, shape (4, 4).
        task: The task (its lift and screw motion) the grasp drives first.
        max_joint_step: Largest change of any joint between neighbouring waypoints, radians.
        then: The later segments of a sequence's run, each with its screw where the earlier ones
            carried it (:func:`sim_harness.sequences.carried`).

    Returns:
        The hover configuration the check found (pass it to :func:`execute_task`, so that the
        motion starts on the branch that was checked), shape (7,); None when not feasible.
    """
    hover_T = hover_pose(pregrasp, task)
    hover = robot.ik_solution(hover_T)
    if not hover.success:
        return None
    pre_T = np.asarray(pregrasp, dtype=np.float64)
    descent = (
        [hover.q]
        if np.allclose(hover_T, pre_T)
        else _follow(robot, line_poses(hover_T, pre_T), hover.q, max_joint_step, True)
    )
    if descent is None:
        return None
    now = robot.joint_positions()
    path = [now + (hover.q - now) * s for s in np.linspace(0.2, 1.0, 5)] + descent[::COLLISION_STRIDE] + descent[-1:]
    if _path_collides(robot, path, robot.default_collision_bodies()):
        return None
    grasp_T = np.asarray(grasp, dtype=np.float64)
    approach = _follow(robot, line_poses(pre_T, grasp_T), descent[-1], max_joint_step, True)
    if approach is None:
        return None
    turn = _follow(robot, carried_poses(grasp_T, [task, *then]), approach[-1], max_joint_step, False)
    if turn is None or _path_collides(robot, turn[::COLLISION_STRIDE] + turn[-1:], (robot.scene.table_id,)):
        return None
    return np.asarray(hover.q, dtype=np.float64)


def carried_poses(grasp: Matrix, tasks: Sequence[Task]) -> list[Matrix]:
    """The TCP poses the hand drives with the object in it: each task's lift (a line) and turn, in turn.

    Starts at ``grasp`` (4, 4); task ``k`` starts where task ``k - 1``'s turn ends, lifts by its
    ``lift`` along the base's z and turns about its lifted screw (:func:`_task_poses`), as
    :func:`execute_task` and then :func:`execute_segment` drive it.
    """
    out: list[Matrix] = []
    at = np.asarray(grasp, dtype=np.float64)
    for k, task in enumerate(tasks):
        start = at.copy()
        start[2, 3] += task.lift
        lift = line_poses(at, start)[:-1] if task.lift > 0 else []  # the lift's line, but for its end
        poses = [*lift, start, *_task_poses(start, task)[1:]]
        out += poses if k == 0 else poses[1:]  # a later task's first pose is where the one before ended
        at = poses[-1]
    return out


#: The static collision checks take every this many configurations of a line or a turn (and its last).
COLLISION_STRIDE = 3


def _path_collides(robot: PandaRobot, configurations: Sequence[NDArray[np.float64]], bodies: Sequence[int]) -> bool:
    """Whether any arm configuration touches one of ``bodies``, the fingers aside (teleports, then restores)."""
    saved = robot.joint_positions()
    try:
        for q in configurations:
            robot.set_joint_positions(q)
            if robot.collisions(bodies, ignore_links=robot.finger_links):
                return True
        return False
    finally:
        robot.set_joint_positions(saved)


@dataclass(frozen=True)
class FeasibleGrasp:
    """A candidate that passed :func:`feasible`, as the arm will drive it.

    Attributes:
        index: The candidate's index in the list given.
        grasp: The TCP pose to drive, shape (4, 4): the candidate's, or its twin's.
        pregrasp: The pre-grasp pose to drive, shape (4, 4).
        hover_q: The hover configuration the check found, shape (7,).
        twin: Whether the candidate passed only as its twin (the wrist turned half a turn,
            :data:`~sim_harness.panda.T_TCP_TWIN`).
    """

    index: int
    grasp: Matrix
    pregrasp: Matrix
    hover_q: NDArray[np.float64]
    twin: bool


def first_feasible(
    robot: PandaRobot,
    candidates: Sequence[tuple[ArrayLike, ArrayLike]],
    task: Task,
    *,
    then: Sequence[Task] = (),
    twins: bool = True,
) -> FeasibleGrasp | None:
    """The first ``(grasp, pregrasp)`` pair that passes :func:`feasible`, in the given order.

    With ``twins`` each candidate that fails is tried again as its twin (``@ T_TCP_TWIN``, the
    same grasp with the wrist turned 180 degrees about the approach) before the next: a planner's
    pose names the grasp, and which of the hand's two symmetric wrists drives it is the
    controller's choice. Pass ``twins=False`` where the candidates hold both already.

    Returns:
        The first feasible candidate, as it will be driven; None when none is.
    """
    for i, (grasp, pregrasp) in enumerate(candidates):
        T, pre = np.asarray(grasp, dtype=np.float64), np.asarray(pregrasp, dtype=np.float64)
        for twin in (False, True) if twins else (False,):
            g, p = (T @ T_TCP_TWIN, pre @ T_TCP_TWIN) if twin else (T, pre)
            hover_q = feasible(robot, g, p, task, then=then)
            if hover_q is not None:
                return FeasibleGrasp(i, g, p, hover_q, twin)
    return None


#: Height of the hover pose above the object's top, metres.
HOVER_CLEARANCE = 0.12


def hover_pose(pregrasp: ArrayLike, task: Task) -> Matrix:
    """The pre-grasp raised to :data:`HOVER_CLEARANCE` above the object's top (unchanged if already higher).

    The arm reaches it with a joint-space move, then goes straight down to the pre-grasp, so that
    the arm does not sweep through the object on its way to a side grasp.
    """
    out = np.array(pregrasp, dtype=np.float64)
    if task.box is not None:
        top = float(task.box.center[2] + task.box.extents[2] / 2)
        out[2, 3] = max(out[2, 3], top + HOVER_CLEARANCE)
    return out


def in_hand(robot: PandaRobot, scene: Scene) -> Matrix:
    """``T_TCP,object`` now, shape (4, 4): how the hand holds the object (its change is the slip)."""
    return invert(robot.tcp_pose()) @ scene.object_pose()


def execute_task(
    scene: Scene,
    robot: PandaRobot,
    grasp: ArrayLike,
    pregrasp: ArrayLike,
    width: float,
    task: Task,
    hover_q: ArrayLike | None = None,
) -> Outcome:
    """Grasp at ``grasp`` (4, 4 TCP pose, base frame) from ``pregrasp`` and run ``task``.

    The arm goes to :func:`hover_pose` (joint space), straight to the pre-grasp, straight to the
    grasp, closes, lifts and turns.

    Args:
        scene: The scene with the object spawned and settled.
        robot: Its Panda (anywhere; it moves from where it is).
        grasp: TCP pose of the grasp.
        pregrasp: TCP pose before the approach.
        width: Opening before closing, metres.
        task: The task: its screw, angle and lift.
        hover_q: The hover configuration :func:`feasible` found; by default IK is solved again.

    Returns:
        The outcome; the scene is left as the motion ends (restore a saved state to try again).
    """
    scene.require_object()  # a scene without an object is a harness fault: raise before moving
    commanded = math.degrees(task.angle)
    R_start = scene.object_pose()[:3, :3]
    robot.open_gripper(min(MAX_OPENING, width + OPENING_CLEARANCE))
    hover = hover_pose(pregrasp, task)
    bodies = robot.default_collision_bodies()
    try:
        if hover_q is None:
            motion = robot.move_to_pose(hover, collision_bodies=bodies, stop_on_collision=True)
        else:
            motion = robot.move_joints(hover_q, collision_bodies=bodies, stop_on_collision=True)
        if not motion.collided and motion.reached and not np.allclose(hover, pregrasp):
            motion = robot.move_linear(pregrasp, collision_bodies=bodies, stop_on_collision=True)
    except UnreachablePoseError as exc:
        return Outcome(False, "pregrasp", exc.message, commanded)
    if motion.collided or not motion.reached:
        hit = ", ".join(f"link {c.robot_link} with body {c.body}" for c in motion.contacts) or "none"
        return Outcome(False, "pregrasp", f"the way to the pre-grasp collided ({hit}) or did not arrive", commanded)
    try:
        approach = robot.move_linear(grasp, collision_bodies=(scene.table_id,), stop_on_collision=True)
    except UnreachablePoseError as exc:
        return Outcome(False, "approach", exc.message, commanded)
    if approach.collided:
        return Outcome(False, "approach", "the hand hit the table on the approach", commanded)
    closed = robot.close_gripper(GRASP_FORCE)
    if not closed.contact:
        palm = " (the palm presses on the object)" if closed.palm_contact else ""
        why = f"the fingers closed to {closed.width * 1000:.1f} mm without both touching{palm}"
        return Outcome(False, "grasp", why, commanded)
    return _lift_and_turn(scene, robot, task, R_start)


def execute_segment(scene: Scene, robot: PandaRobot, task: Task) -> Outcome:
    """Run one more segment of a sequence with the object already in the hand: lift, then turn.

    The slip is measured from the segment's start (the hand closed on an earlier segment).

    Returns:
        The segment's outcome (stage ``task`` when the arm could not follow the turn).
    """
    return _lift_and_turn(scene, robot, task, scene.object_pose()[:3, :3])


def _lift_and_turn(scene: Scene, robot: PandaRobot, task: Task, R_start: Matrix) -> Outcome:
    """The task's lift and turn with the object in the hand, measured against ``R_start`` and the hand now."""
    body = scene.require_object()
    held = in_hand(robot, scene)
    with scene.engaged_load():  # a task wrench (sim_harness.loads) acts from the grasp to the end
        try:
            if task.lift > 0:
                lifted = robot.tcp_pose()
                lifted[2, 3] += task.lift
                robot.move_linear(lifted, max_velocity=0.3)
            robot.follow_poses(_task_poses(robot.tcp_pose(), task)[1:], max_velocity=0.4)
        except UnreachablePoseError as exc:
            return _measured(scene, robot, task, held, R_start, "task", exc.message, body)
        robot.hold(60)
        return _measured(scene, robot, task, held, R_start, "done", "", body)


def _measured(
    scene: Scene, robot: PandaRobot, task: Task, held: Matrix, R_start: Matrix, stage: str, reason: str, body: int
) -> Outcome:
    commanded = math.degrees(task.angle)
    turned = math.degrees(turned_angle(R_start, scene.object_pose()[:3, :3], task.axis))
    left, right = robot.finger_contacts(body)
    dropped = not (left and right)
    now = in_hand(robot, scene)
    slip_mm = float(np.linalg.norm(now[:3, 3] - held[:3, 3])) * 1000.0
    slip_deg = math.degrees(rotation_angle(held[:3, :3], now[:3, :3]))
    ok = (
        stage == "done"
        and turned * math.copysign(1.0, commanded) >= SUCCESS_FRACTION * abs(commanded)
        and not dropped
        and slip_mm < SLIP_POSITION_BOUND * 1000.0
        and slip_deg < math.degrees(SLIP_ANGLE_BOUND)
    )
    if not reason:
        if dropped:
            reason = "dropped"
        elif turned * math.copysign(1.0, commanded) < SUCCESS_FRACTION * abs(commanded):
            reason = f"turned {turned:.1f} of {commanded:.0f} degrees"
        elif not ok:
            reason = f"slipped {slip_mm:.1f} mm / {slip_deg:.1f} degrees in the hand"
    return Outcome(ok, stage, reason, commanded, turned, dropped, slip_mm, slip_deg)
