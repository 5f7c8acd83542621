"""The Panda's joints in PyBullet: lookup by name, state, teleporting, motor commands, the TCP pose.

:class:`PandaJoints` is the base the robot's concerns build on (:mod:`sim_harness.kinematics`,
:mod:`sim_harness.trajectories`, :mod:`sim_harness.gripper`, :mod:`sim_harness.collisions`,
composed in :class:`sim_harness.robot.PandaRobot`). The arm and the fingers are driven by
PyBullet's position motors; the finger motors keep the last command, so a closed gripper keeps
squeezing while the arm moves. Frames and the TCP: :mod:`sim_harness.panda`.
"""

from __future__ import annotations

import numpy as np
import pybullet as p
from numpy.typing import ArrayLike, NDArray

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.se3 import matrix_from_pose
from sim_harness.panda import (
    ARM_FORCES,
    ARM_JOINT_NAMES,
    FINGER_FORCE,
    FINGER_JOINT_NAMES,
    FINGER_SPEED,
    HAND_LINK_NAME,
    HOME_Q,
    MAX_OPENING,
    T_HAND_TCP,
)
from sim_harness.scene import Scene

Matrix = NDArray[np.float64]
Vector = NDArray[np.float64]
#: A saved joint state: ``(joint index, position, velocity)`` for every movable joint.
JointState = list[tuple[int, float, float]]


class PandaJoints:
    """The Panda of a :class:`Scene`: its joints, their state and their motors.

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
        """Look the joints and links up by name and read their limits (the robot does not move)."""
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
        self._movable_lower = [lower[j] for j in self._movable]
        self._movable_upper = [upper[j] for j in self._movable]
        self._finger_force = FINGER_FORCE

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
            opening: Finger opening to set, metres (capped at :data:`MAX_OPENING`), or ``None``
                to leave the fingers.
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

    def hold(self, steps: int) -> None:
        """Step the simulation ``steps`` times with the current motor commands."""
        self.scene.step(steps)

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

    def _save_joints(self) -> JointState:
        states = p.getJointStates(self.body, self._movable, physicsClientId=self._cid)
        return [(j, float(s[0]), float(s[1])) for j, s in zip(self._movable, states, strict=True)]

    def _restore_joints(self, saved: JointState) -> None:
        for j, position, velocity in saved:
            p.resetJointState(self.body, j, position, velocity, physicsClientId=self._cid)
