"""Control of the simulated Franka Panda: kinematics, joint and Cartesian motion, the gripper.

Frames (base frame = world frame, z up, metres):

* ``panda_hand`` (the flange link) has ``z`` out of the flange and the fingers sliding along its
  ``y`` axis (``panda_finger_joint1`` along +y, ``panda_finger_joint2`` along -y).
* The TCP frame has the hand's axes (``z`` = approach, ``y`` = closing direction, ``x = y x z``)
  and its origin :data:`TCP_OFFSET` = 0.1034 m along the hand's ``z``, between the fingertips:
  ``T_base,TCP = T_base,hand @ T_HAND_TCP``.

The arm and the fingers are driven by PyBullet's position motors; the finger motors keep the
last command, so a closed gripper keeps squeezing while the arm moves. A gear constraint couples
the two fingers (equal travel) as the hand's single rack does.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np
import pybullet as p
from numpy.typing import ArrayLike, NDArray

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.se3 import invert, matrix_from_pose, pose_from_matrix, validate_transform
from sim_harness.errors import UnreachablePoseError
from sim_harness.motion import interpolate_poses, rotation_angle
from sim_harness.scene import Scene

Matrix = NDArray[np.float64]
Vector = NDArray[np.float64]

#: Names of the seven arm joints, base to flange.
ARM_JOINT_NAMES = tuple(f"panda_joint{i}" for i in range(1, 8))
#: Names of the two finger joints (prismatic, 0 to 0.04 m each).
FINGER_JOINT_NAMES = ("panda_finger_joint1", "panda_finger_joint2")
#: The flange link whose pose IK targets.
HAND_LINK_NAME = "panda_hand"
#: Flange to TCP along the hand's z axis, metres.
TCP_OFFSET = 0.1034
#: ``T_hand,TCP``: a pure translation of TCP_OFFSET along z, shape (4, 4).
T_HAND_TCP: Matrix = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, TCP_OFFSET], [0.0, 0.0, 0.0, 1.0]]
)
#: Home configuration, radians: hand pointing down above the table, TCP at about (0.31, 0, 0.49).
HOME_Q = (0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4)
#: Joint torque limits of the arm motors, N m (Franka datasheet).
ARM_FORCES = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
#: Largest finger opening (distance between the finger joints), metres.
MAX_OPENING = 0.08
#: Default squeezing force of each finger motor, newtons.
FINGER_FORCE = 40.0
#: Lateral friction of the finger pads (PyBullet multiplies it with the object's coefficient).
FINGER_FRICTION = 1.0
#: Torsional friction of the finger pads, metres (multiplied with the object's coefficient).
FINGER_SPINNING_FRICTION = 1.0
#: Largest force of the constraint that couples the two fingers, newtons.
FINGER_GEAR_FORCE = 100.0
#: Finger speed when opening and closing, m/s per finger.
FINGER_SPEED = 0.1
#: Default IK acceptance: position residual (metres) and orientation residual (radians).
IK_POSITION_TOLERANCE = 0.005
IK_ORIENTATION_TOLERANCE = math.radians(3.0)


@dataclass(frozen=True)
class IKSolution:
    """An inverse-kinematics answer.

    Attributes:
        q: The seven arm joint angles, radians, shape (7,).
        position_error: Distance of the reached TCP from the target, metres.
        orientation_error: Angle between the reached and the target TCP orientation, radians.
        success: Both residuals within the requested tolerances.
    """

    q: Vector
    position_error: float
    orientation_error: float
    success: bool


@dataclass(frozen=True)
class Contact:
    """A robot link touching (or within the margin of) another body.

    Attributes:
        body: PyBullet id of the other body.
        robot_link: Link index on the robot (-1 is the base).
        distance: Signed distance, metres (negative: penetration).
    """

    body: int
    robot_link: int
    distance: float


@dataclass(frozen=True)
class MotionResult:
    """The outcome of a joint or Cartesian motion.

    Attributes:
        reached: The final joint error is within the tolerance.
        collided: A checked collision occurred on the way (see ``contacts``).
        steps: Physics steps taken.
        joint_error: Largest final |q - q_target| over the arm joints, radians.
        contacts: The collisions found, first occurrence of each (body, link) pair.
    """

    reached: bool
    collided: bool
    steps: int
    joint_error: float
    contacts: tuple[Contact, ...] = ()


@dataclass(frozen=True)
class GripperResult:
    """The outcome of closing the gripper.

    Attributes:
        width: Final distance between the finger joints (sum of both), metres.
        contact: Both fingers touch the object.
        left_contact: ``panda_leftfinger`` touches the object.
        right_contact: ``panda_rightfinger`` touches the object.
        steps: Physics steps taken.
    """

    width: float
    contact: bool
    left_contact: bool
    right_contact: bool
    steps: int


def _smooth(s: float) -> float:
    """Quintic time scaling from 0 to 1 with zero velocity and acceleration at both ends."""
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


class PandaRobot:
    """The Panda of a :class:`Scene`.

    Attributes:
        scene: The scene whose robot this is.
        body: PyBullet body id of the robot.
        arm_joints: Joint indices of panda_joint1..7.
        finger_joints: Joint indices of the left and right finger.
        finger_links: Link indices of the left and right finger (same as the joint indices).
        hand_link: Link index of ``panda_hand``.
        lower: Lower arm joint limits, radians, shape (7,).
        upper: Upper arm joint limits, radians, shape (7,).
    """

    def __init__(self, scene: Scene) -> None:
        """Look the joints up by name, set the finger friction and go home."""
        self.scene = scene
        self.body = scene.robot_id
        self._cid = scene.client
        joints: dict[str, int] = {}
        links: dict[str, int] = {}
        lower: dict[int, float] = {}
        upper: dict[int, float] = {}
        self._movable: list[int] = []
        for j in range(p.getNumJoints(self.body, physicsClientId=self._cid)):
            info = p.getJointInfo(self.body, j, physicsClientId=self._cid)
            joints[info[1].decode()] = j
            links[info[12].decode()] = j
            lower[j], upper[j] = float(info[8]), float(info[9])
            if info[2] != p.JOINT_FIXED:
                self._movable.append(j)
        self.arm_joints = tuple(joints[n] for n in ARM_JOINT_NAMES)
        self.finger_joints = tuple(joints[n] for n in FINGER_JOINT_NAMES)
        self.finger_links = self.finger_joints
        self.hand_link = links[HAND_LINK_NAME]
        self.lower = np.array([lower[j] for j in self.arm_joints])
        self.upper = np.array([upper[j] for j in self.arm_joints])
        self._ik_lower = [lower[j] for j in self._movable]
        self._ik_upper = [upper[j] for j in self._movable]
        self._ik_range = [u - lo for lo, u in zip(self._ik_lower, self._ik_upper, strict=True)]
        self._rng = np.random.default_rng(0)
        for link in self.finger_links:
            p.changeDynamics(
                self.body,
                link,
                lateralFriction=FINGER_FRICTION,
                spinningFriction=FINGER_SPINNING_FRICTION,
                physicsClientId=self._cid,
            )
        # The real hand drives both fingers through one rack: a gear constraint keeps q1 = q2, so
        # a sideways load (gravity when the hand is tilted) cannot push both fingers one way.
        self._finger_gear = p.createConstraint(
            self.body,
            self.finger_joints[0],
            self.body,
            self.finger_joints[1],
            jointType=p.JOINT_GEAR,
            jointAxis=[1.0, 0.0, 0.0],
            parentFramePosition=[0.0, 0.0, 0.0],
            childFramePosition=[0.0, 0.0, 0.0],
            physicsClientId=self._cid,
        )
        p.changeConstraint(
            self._finger_gear, gearRatio=-1.0, erp=0.1, maxForce=FINGER_GEAR_FORCE, physicsClientId=self._cid
        )
        self._finger_force = FINGER_FORCE
        self.reset_home()

    # -- state ------------------------------------------------------------------------------

    def joint_positions(self) -> Vector:
        """Current arm joint angles, radians, shape (7,)."""
        states = p.getJointStates(self.body, list(self.arm_joints), physicsClientId=self._cid)
        return np.array([s[0] for s in states], dtype=np.float64)

    def finger_positions(self) -> Vector:
        """Current finger joint positions (left, right), metres, shape (2,)."""
        states = p.getJointStates(self.body, list(self.finger_joints), physicsClientId=self._cid)
        return np.array([s[0] for s in states], dtype=np.float64)

    def finger_width(self) -> float:
        """Opening of the gripper: the sum of the finger joint positions, metres.

        The finger collision meshes are about 2 mm closer to each other than this nominal width.
        """
        return float(self.finger_positions().sum())

    def set_joint_positions(self, q: ArrayLike, opening: float | None = None) -> None:
        """Teleport the arm (and optionally the fingers) and hold it there with the motors.

        Args:
            q: Seven arm joint angles, radians.
            opening: Finger opening to set, metres, or ``None`` to leave the fingers.
        """
        qa = self._check_q(q)
        for j, value in zip(self.arm_joints, qa, strict=True):
            p.resetJointState(self.body, j, float(value), 0.0, physicsClientId=self._cid)
        self._command_arm(qa, np.zeros(7))
        if opening is not None:
            half = 0.5 * min(max(opening, 0.0), MAX_OPENING)
            for j in self.finger_joints:
                p.resetJointState(self.body, j, half, 0.0, physicsClientId=self._cid)
            self._command_fingers(half, self._finger_force)

    def reset_home(self, opening: float = MAX_OPENING) -> None:
        """Teleport to :data:`HOME_Q` with the gripper ``opening`` metres open."""
        self.set_joint_positions(HOME_Q, opening=opening)

    def hand_pose(self) -> Matrix:
        """``T_base,hand`` of the ``panda_hand`` link frame, shape (4, 4)."""
        state = p.getLinkState(self.body, self.hand_link, computeForwardKinematics=True, physicsClientId=self._cid)
        return matrix_from_pose(np.asarray(state[4]), np.asarray(state[5]))

    def tcp_pose(self) -> Matrix:
        """``T_base,TCP`` (hand pose times :data:`T_HAND_TCP`), shape (4, 4)."""
        return self.hand_pose() @ T_HAND_TCP

    def forward_kinematics(self, q: ArrayLike) -> Matrix:
        """``T_base,TCP`` at arm angles ``q`` (radians, shape (7,)), without moving the robot."""
        qa = self._check_q(q)
        saved = self._save_joints()
        try:
            self._reset_arm(qa)
            return self.tcp_pose()
        finally:
            self._restore_joints(saved)

    # -- kinematics -------------------------------------------------------------------------

    def ik_solution(
        self,
        T_base_tcp: ArrayLike,
        *,
        seed: ArrayLike | None = None,
        position_tolerance: float = IK_POSITION_TOLERANCE,
        orientation_tolerance: float = IK_ORIENTATION_TOLERANCE,
        restarts: int = 4,
        iterations: int = 40,
        try_home: bool = True,
    ) -> IKSolution:
        """Solve IK for a TCP pose; never raises for an unreachable pose (see ``success``).

        Calls PyBullet's damped-least-squares IK on the flange pose ``T_base,TCP @ inv(T_HAND_TCP)``
        with joint limits and the seed as rest pose, resetting the joints to each answer and
        calling again until the residual stops shrinking. Tries the seed, then home, then
        ``restarts`` random configurations (fixed generator). The robot's state is restored.

        Args:
            T_base_tcp: Target TCP pose, shape (4, 4).
            seed: Start configuration, radians, shape (7,); default the current one.
            position_tolerance: Accepted position residual, metres.
            orientation_tolerance: Accepted orientation residual, radians.
            restarts: Number of random restarts after the seed and home.
            iterations: Outer IK iterations per start.
            try_home: Also start from :data:`HOME_Q` when the seed fails.

        Returns:
            The best solution found (the first that succeeds).
        """
        target = validate_transform(T_base_tcp, field="T_base_tcp")
        flange = target @ invert(T_HAND_TCP)
        pos, quat = pose_from_matrix(flange, validate=False)
        starts = [self.joint_positions() if seed is None else self._check_q(seed)]
        starts += [np.asarray(HOME_Q)] if try_home else []
        starts += [self._rng.uniform(self.lower, self.upper) for _ in range(restarts)]
        saved = self._save_joints()
        best: IKSolution | None = None
        try:
            for start in starts:
                solution = self._ik_from(
                    start, target, pos, quat, iterations, position_tolerance, orientation_tolerance
                )
                if (
                    best is None
                    or (solution.success and not best.success)
                    or (solution.success == best.success and solution.position_error < best.position_error)
                ):
                    best = solution
                if solution.success:
                    break
        finally:
            self._restore_joints(saved)
        assert best is not None
        return best

    def _ik_from(
        self,
        start: Vector,
        target: Matrix,
        pos: Vector,
        quat: Vector,
        iterations: int,
        position_tolerance: float,
        orientation_tolerance: float,
    ) -> IKSolution:
        q = np.clip(start, self.lower, self.upper)
        self._reset_arm(q)
        fingers = self.finger_positions().tolist()
        rest = [*q.tolist(), *fingers]
        pe, oe = self._residual(target)
        for it in range(iterations):
            # The null-space form (limits, rest pose) chooses the branch; plain damped least
            # squares from there removes the small bias the rest-pose pull leaves.
            limits = (
                {
                    "lowerLimits": self._ik_lower,
                    "upperLimits": self._ik_upper,
                    "jointRanges": self._ik_range,
                    "restPoses": rest,
                }
                if it < iterations // 2 and pe > 0.02
                else {}
            )
            raw = p.calculateInverseKinematics(
                self.body,
                self.hand_link,
                pos.tolist(),
                quat.tolist(),
                maxNumIterations=50,
                residualThreshold=1e-6,
                physicsClientId=self._cid,
                **limits,
            )
            q = np.clip(np.asarray(raw[:7], dtype=np.float64), self.lower, self.upper)
            self._reset_arm(q)
            new_pe, new_oe = self._residual(target)
            stalled = abs(new_pe - pe) < 1e-7 and abs(new_oe - oe) < 1e-6
            pe, oe = new_pe, new_oe
            if (pe < 1e-4 and oe < 1e-3) or stalled:
                break
        return IKSolution(q, pe, oe, pe <= position_tolerance and oe <= orientation_tolerance)

    def _residual(self, target: Matrix) -> tuple[float, float]:
        reached = self.tcp_pose()
        return (
            float(np.linalg.norm(reached[:3, 3] - target[:3, 3])),
            rotation_angle(reached[:3, :3], target[:3, :3]),
        )

    def ik(
        self,
        T_base_tcp: ArrayLike,
        *,
        seed: ArrayLike | None = None,
        position_tolerance: float = IK_POSITION_TOLERANCE,
        orientation_tolerance: float = IK_ORIENTATION_TOLERANCE,
    ) -> Vector:
        """Joint angles (radians, shape (7,)) that put the TCP at ``T_base_tcp`` (4, 4).

        Args:
            T_base_tcp: Target TCP pose, shape (4, 4).
            seed: Start configuration, radians, shape (7,); default the current one.
            position_tolerance: Accepted position residual, metres.
            orientation_tolerance: Accepted orientation residual, radians.

        Raises:
            UnreachablePoseError: no solution within the tolerances.
        """
        solution = self.ik_solution(
            T_base_tcp,
            seed=seed,
            position_tolerance=position_tolerance,
            orientation_tolerance=orientation_tolerance,
        )
        if not solution.success:
            target = np.asarray(T_base_tcp, dtype=np.float64)
            raise UnreachablePoseError(
                f"no IK solution for the TCP at {np.round(target[:3, 3], 4).tolist()}: best residual "
                f"{solution.position_error * 1000:.1f} mm / {math.degrees(solution.orientation_error):.1f} deg; "
                "move the target closer to the base (x 0.3-0.75 m) or change its orientation",
                field="T_base_tcp",
            )
        return solution.q

    # -- motion -----------------------------------------------------------------------------

    def move_joints(
        self,
        q: ArrayLike,
        *,
        max_velocity: float = 1.0,
        tolerance: float = 0.005,
        settle_time: float = 1.0,
        collision_bodies: Sequence[int] = (),
        ignore_links: Collection[int] = (),
        stop_on_collision: bool = False,
    ) -> MotionResult:
        """Drive the arm to ``q`` along a straight joint-space path, stepping the simulation.

        Args:
            q: Target arm angles, radians, shape (7,).
            max_velocity: Peak joint speed, rad/s.
            tolerance: Accepted final joint error, radians.
            settle_time: Extra simulated seconds allowed to reach the tolerance.
            collision_bodies: Bodies to check against the robot's links (base excluded).
            ignore_links: Robot link indices not checked (e.g. the fingers when grasping).
            stop_on_collision: End the motion at the first collision.
        """
        return self._follow_joint_path(
            [self.joint_positions(), self._check_q(q)],
            max_velocity=max_velocity,
            tolerance=tolerance,
            settle_time=settle_time,
            collision_bodies=collision_bodies,
            ignore_links=ignore_links,
            stop_on_collision=stop_on_collision,
        )

    def move_to_pose(
        self,
        T_base_tcp: ArrayLike,
        *,
        max_velocity: float = 1.0,
        collision_bodies: Sequence[int] = (),
        ignore_links: Collection[int] = (),
        stop_on_collision: bool = False,
    ) -> MotionResult:
        """Solve IK for ``T_base_tcp`` (4, 4) and :meth:`move_joints` there (a joint-space path).

        Args:
            T_base_tcp: Target TCP pose, base frame.
            max_velocity: Peak joint speed, rad/s.
            collision_bodies: Bodies to check against the robot's links (base excluded).
            ignore_links: Robot link indices not checked.
            stop_on_collision: End the motion at the first collision.

        Raises:
            UnreachablePoseError: the pose has no IK solution.
        """
        q = self.ik(T_base_tcp)
        return self.move_joints(
            q,
            max_velocity=max_velocity,
            collision_bodies=collision_bodies,
            ignore_links=ignore_links,
            stop_on_collision=stop_on_collision,
        )

    def move_linear(
        self,
        T_target: ArrayLike,
        steps: int | None = None,
        *,
        max_velocity: float = 0.5,
        collision_bodies: Sequence[int] = (),
        ignore_links: Collection[int] = (),
        stop_on_collision: bool = False,
    ) -> MotionResult:
        """Move the TCP along a straight line (slerp for the orientation) to ``T_target`` (4, 4).

        Args:
            T_target: Final TCP pose, base frame.
            steps: IK waypoints; default one per 5 mm or 3 degrees (at least 2).
            max_velocity: Peak joint speed, rad/s.
            collision_bodies: Bodies to check against the robot's links (base excluded).
            ignore_links: Robot link indices not checked.
            stop_on_collision: End the motion at the first collision.

        Raises:
            UnreachablePoseError: a waypoint cannot be reached on the current IK branch.
        """
        start = self.tcp_pose()
        target = validate_transform(T_target, field="T_target")
        if steps is None:
            distance = float(np.linalg.norm(target[:3, 3] - start[:3, 3]))
            angle = rotation_angle(start[:3, :3], target[:3, :3])
            steps = max(2, math.ceil(distance / 0.005), math.ceil(angle / math.radians(3.0)))
        return self.follow_poses(
            interpolate_poses(start, target, steps)[1:],
            max_velocity=max_velocity,
            collision_bodies=collision_bodies,
            ignore_links=ignore_links,
            stop_on_collision=stop_on_collision,
        )

    def follow_poses(
        self,
        poses: Sequence[ArrayLike],
        *,
        max_velocity: float = 0.5,
        tolerance: float = 0.005,
        settle_time: float = 1.0,
        collision_bodies: Sequence[int] = (),
        ignore_links: Collection[int] = (),
        stop_on_collision: bool = False,
        max_joint_step: float = 0.5,
    ) -> MotionResult:
        """Move the TCP through a list of poses (e.g. :func:`sim_harness.motion.screw_motion_poses`).

        Solves IK for every pose first (each seeded with the previous answer, so the path stays
        on one branch), then drives the joints through the waypoints in one smooth motion with
        the finger motors still squeezing.

        Args:
            poses: TCP poses ``T_base,TCP``, each shape (4, 4).
            max_velocity: Peak joint speed, rad/s (slower keeps a grasped object in the hand).
            tolerance: Accepted final joint error, radians.
            settle_time: Extra simulated seconds allowed at the end.
            collision_bodies: Bodies to check against the robot's links (base excluded).
            ignore_links: Robot link indices not checked.
            stop_on_collision: End the motion at the first collision.
            max_joint_step: Largest joint change between consecutive poses, radians; a larger
                one means IK jumped to another arm configuration (the first pose may jump).

        Raises:
            UnreachablePoseError: a pose has no IK solution on the current branch (the message
                gives its index).
        """
        path = [self.joint_positions()]
        for i, pose in enumerate(poses):
            solution = self.ik_solution(pose, seed=path[-1], restarts=0, try_home=False)
            step = float(np.abs(solution.q - path[-1]).max())
            if not solution.success or (i > 0 and step > max_joint_step):
                target = np.asarray(pose, dtype=np.float64)
                raise UnreachablePoseError(
                    f"pose {i} of {len(poses)} (TCP at {np.round(target[:3, 3], 4).tolist()}) cannot be reached "
                    f"continuously from the previous one: residual {solution.position_error * 1000:.1f} mm / "
                    f"{math.degrees(solution.orientation_error):.1f} deg, joint step {step:.2f} rad; the path "
                    "runs into a joint limit or singularity, so start from another grasp or turn the other way",
                    field=f"poses[{i}]",
                )
            path.append(solution.q)
        return self._follow_joint_path(
            path,
            max_velocity=max_velocity,
            tolerance=tolerance,
            settle_time=settle_time,
            collision_bodies=collision_bodies,
            ignore_links=ignore_links,
            stop_on_collision=stop_on_collision,
        )

    def hold(self, steps: int) -> None:
        """Step the simulation ``steps`` times with the current motor commands."""
        self.scene.step(steps)

    def _follow_joint_path(
        self,
        path: list[Vector],
        *,
        max_velocity: float,
        tolerance: float,
        settle_time: float,
        collision_bodies: Sequence[int],
        ignore_links: Collection[int],
        stop_on_collision: bool,
        check_every: int = 4,
    ) -> MotionResult:
        if max_velocity <= 0:
            raise InvalidInputError(f"max_velocity must be positive, got {max_velocity}", field="max_velocity")
        dt = self.scene.time_step
        waypoints = np.asarray(path, dtype=np.float64)
        seg = np.abs(np.diff(waypoints, axis=0)).max(axis=1) if len(waypoints) > 1 else np.zeros(0)
        knots = np.concatenate([[0.0], np.cumsum(seg)])
        length = float(knots[-1])
        # The quintic time scaling peaks at 1.875x the mean speed.
        duration = max(1.875 * length / max_velocity, 0.05)
        n_steps = max(1, math.ceil(duration / dt))
        found: dict[tuple[int, int], Contact] = {}
        steps = 0
        stopped = False
        total = n_steps + math.ceil(settle_time / dt)
        for k in range(1, total + 1):
            if k <= n_steps:
                s = _smooth(k / n_steps) * length
                q_ref = np.array([np.interp(s, knots, waypoints[:, i]) for i in range(7)])
                self._command_arm(q_ref, None)
            self.scene.step(1)
            steps = k
            if collision_bodies and k % check_every == 0:
                for contact in self.collisions(collision_bodies, ignore_links=ignore_links):
                    found.setdefault((contact.body, contact.robot_link), contact)
                if found and stop_on_collision:
                    stopped = True
                    break
            if k >= n_steps and float(np.abs(self.joint_positions() - waypoints[-1]).max()) < tolerance:
                break
        if stopped:
            self._command_arm(self.joint_positions(), np.zeros(7))
        error = float(np.abs(self.joint_positions() - waypoints[-1]).max())
        return MotionResult(error < tolerance, bool(found), steps, error, tuple(found.values()))

    # -- collisions -------------------------------------------------------------------------

    def collisions(
        self, bodies: Sequence[int], *, ignore_links: Collection[int] = (), margin: float = 0.0
    ) -> tuple[Contact, ...]:
        """Robot links (base excluded) within ``margin`` metres of any of ``bodies``.

        Uses ``p.getClosestPoints``; returns the closest contact of each (body, link) pair.
        """
        out: dict[tuple[int, int], Contact] = {}
        for body in bodies:
            points = p.getClosestPoints(self.body, body, margin, physicsClientId=self._cid)
            for point in points:
                link, distance = int(point[3]), float(point[8])
                if link < 0 or link in ignore_links:
                    continue
                key = (body, link)
                if key not in out or distance < out[key].distance:
                    out[key] = Contact(body, link, distance)
        return tuple(out.values())

    def default_collision_bodies(self) -> tuple[int, ...]:
        """The table and, if spawned, the object."""
        obj = self.scene.object_id
        return (self.scene.table_id,) if obj is None else (self.scene.table_id, obj)

    # -- gripper ----------------------------------------------------------------------------

    def open_gripper(self, width: float = MAX_OPENING, *, timeout: float = 1.0) -> float:
        """Open (or close without force) the fingers to ``width`` metres; returns the reached width."""
        half = 0.5 * min(max(width, 0.0), MAX_OPENING)
        self._command_fingers(half, self._finger_force)
        for _ in range(math.ceil(timeout / self.scene.time_step)):
            self.scene.step(1)
            if float(np.abs(self.finger_positions() - half).max()) < 5e-4:
                break
        return self.finger_width()

    def close_gripper(self, force: float = FINGER_FORCE, *, timeout: float = 1.5) -> GripperResult:
        """Close both fingers with ``force`` newtons each until they stop; they keep squeezing.

        Args:
            force: Force limit of each finger motor, newtons.
            timeout: Simulated seconds allowed, seconds.

        Returns:
            The final width and which fingers touch the spawned object.
        """
        if force <= 0:
            raise InvalidInputError(f"force must be positive, got {force}", field="force")
        self._finger_force = force
        self._command_fingers(0.0, force)
        still = 0
        steps = 0
        previous = self.finger_positions()
        for k in range(1, math.ceil(timeout / self.scene.time_step) + 1):
            self.scene.step(1)
            steps = k
            now = self.finger_positions()
            moving = float(np.abs(now - previous).max()) > 2e-6
            previous = now
            still = 0 if moving else still + 1
            if k > 20 and (still >= 10 or now.sum() < 1e-4):
                break
        left, right = self.finger_contacts()
        return GripperResult(self.finger_width(), left and right, left, right, steps)

    def finger_contacts(self, body: int | None = None) -> tuple[bool, bool]:
        """Whether the left and right finger touch ``body`` (default: the spawned object)."""
        target = self.scene.object_id if body is None else body
        if target is None:
            return (False, False)
        left, right = (
            len(p.getContactPoints(self.body, target, linkIndexA=link, physicsClientId=self._cid)) > 0
            for link in self.finger_links
        )
        return (left, right)

    # -- internals --------------------------------------------------------------------------

    def _check_q(self, q: ArrayLike) -> Vector:
        arr = np.asarray(q, dtype=np.float64)
        if arr.shape != (7,) or not np.all(np.isfinite(arr)):
            raise InvalidInputError(f"q must be 7 finite joint angles, got {arr.tolist()}", field="q")
        return arr

    def _command_arm(self, q: Vector, velocity: Vector | None) -> None:
        for i, j in enumerate(self.arm_joints):
            p.setJointMotorControl2(
                self.body,
                j,
                p.POSITION_CONTROL,
                targetPosition=float(q[i]),
                targetVelocity=0.0 if velocity is None else float(velocity[i]),
                force=ARM_FORCES[i],
                positionGain=0.3,
                velocityGain=1.0,
                physicsClientId=self._cid,
            )

    def _command_fingers(self, half: float, force: float) -> None:
        for j in self.finger_joints:
            p.setJointMotorControl2(
                self.body,
                j,
                p.POSITION_CONTROL,
                targetPosition=half,
                force=force,
                maxVelocity=FINGER_SPEED,
                physicsClientId=self._cid,
            )

    def _reset_arm(self, q: Vector) -> None:
        for j, value in zip(self.arm_joints, q, strict=True):
            p.resetJointState(self.body, j, float(value), physicsClientId=self._cid)

    def _save_joints(self) -> list[tuple[int, float, float]]:
        states = p.getJointStates(self.body, self._movable, physicsClientId=self._cid)
        return [(j, float(s[0]), float(s[1])) for j, s in zip(self._movable, states, strict=True)]

    def _restore_joints(self, saved: list[tuple[int, float, float]]) -> None:
        for j, position, velocity in saved:
            p.resetJointState(self.body, j, position, velocity, physicsClientId=self._cid)
