"""The Panda's motions: joint-space moves, straight Cartesian moves and following a list of TCP poses.

Every motion becomes one path of arm configurations, driven by the position motors along a
quintic time scaling (zero velocity and acceleration at both ends) while the simulation steps,
and optionally checked for collisions on the way (:mod:`sim_harness.collisions`). Cartesian
targets are solved by :mod:`sim_harness.kinematics`, each waypoint seeded with the previous
answer so that the path stays on one branch; :class:`PandaTrajectories` adds the motions to the
robot.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from typing import TypedDict, Unpack

import numpy as np
from numpy.typing import ArrayLike, NDArray

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.se3 import validate_transform
from sim_harness.collisions import Contact, PandaCollisions
from sim_harness.errors import UnreachablePoseError
from sim_harness.kinematics import PandaKinematics
from sim_harness.motion import line_poses

Vector = NDArray[np.float64]

#: Peak speed of the quintic time scaling over its mean speed (15/8).
QUINTIC_PEAK = 1.875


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


def quintic(s: float) -> float:
    """Quintic time scaling ``10 s^3 - 15 s^4 + 6 s^5`` of ``s`` clipped to [0, 1], in [0, 1].

    Its velocity and acceleration are zero at both ends; its peak velocity (at ``s = 1/2``) is
    :data:`QUINTIC_PEAK` times the mean.
    """
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


class CollisionCheck(TypedDict, total=False):
    """What a motion checks on the way (keywords of every motion; none set: nothing is checked).

    Attributes:
        collision_bodies: Bodies to check against the robot's links (base excluded), every few
            physics steps (:meth:`~sim_harness.collisions.PandaCollisions.collisions`).
        ignore_links: Robot link indices not checked (e.g. the fingers when grasping).
        stop_on_collision: End the motion at the first collision (default False).
    """

    collision_bodies: Sequence[int]
    ignore_links: Collection[int]
    stop_on_collision: bool


class PandaTrajectories(PandaKinematics, PandaCollisions):
    """Joint, Cartesian and pose-following motions of the Panda, stepping the simulation."""

    def move_joints(
        self,
        q: ArrayLike,
        *,
        max_velocity: float = 1.0,
        tolerance: float = 0.005,
        settle_time: float = 1.0,
        **check: Unpack[CollisionCheck],
    ) -> MotionResult:
        """Drive the arm to ``q`` along a straight joint-space path, stepping the simulation.

        Args:
            q: Target arm angles, radians, shape (7,).
            max_velocity: Peak joint speed, rad/s.
            tolerance: Accepted final joint error, radians.
            settle_time: Extra simulated seconds allowed to reach the tolerance.
            check: What to check on the way (:class:`CollisionCheck`).
        """
        path = [self.joint_positions(), self._check_q(q)]
        return self._follow_joint_path(path, max_velocity, tolerance, settle_time, **check)

    def move_to_pose(
        self, T_base_tcp: ArrayLike, *, max_velocity: float = 1.0, **check: Unpack[CollisionCheck]
    ) -> MotionResult:
        """Solve IK for ``T_base_tcp`` (4, 4) and :meth:`move_joints` there (a joint-space path).

        Args:
            T_base_tcp: Target TCP pose, base frame.
            max_velocity: Peak joint speed, rad/s.
            check: What to check on the way (:class:`CollisionCheck`).

        Raises:
            UnreachablePoseError: the pose has no IK solution.
        """
        return self.move_joints(self.ik(T_base_tcp), max_velocity=max_velocity, **check)

    def move_linear(
        self,
        T_target: ArrayLike,
        steps: int | None = None,
        *,
        max_velocity: float = 0.5,
        **check: Unpack[CollisionCheck],
    ) -> MotionResult:
        """Move the TCP along a straight line (slerp for the orientation) to ``T_target`` (4, 4).

        Args:
            T_target: Final TCP pose, base frame.
            steps: IK waypoints; default one per 5 mm or 3 degrees (at least 2).
            max_velocity: Peak joint speed, rad/s.
            check: What to check on the way (:class:`CollisionCheck`).

        Raises:
            UnreachablePoseError: a waypoint cannot be reached on the current IK branch.
        """
        target = validate_transform(T_target, field="T_target")
        return self.follow_poses(line_poses(self.tcp_pose(), target, steps), max_velocity=max_velocity, **check)

    def ik_path(
        self,
        poses: Sequence[ArrayLike],
        start: ArrayLike,
        *,
        max_joint_step: float = 0.5,
        first_may_jump: bool = True,
    ) -> list[Vector]:
        """The IK chain through ``poses`` from the configuration ``start``, each seeded with the previous answer.

        What :meth:`follow_poses` drives through, and what a feasibility check walks before moving.
        The robot's state is unchanged.

        Args:
            poses: TCP poses ``T_base,TCP``, each shape (4, 4).
            start: The arm's configuration before the first pose, radians, shape (7,).
            max_joint_step: Largest joint change between consecutive configurations, radians; a
                larger one means IK jumped to another arm configuration.
            first_may_jump: Whether the first pose may be any distance from ``start``.

        Returns:
            One configuration per pose, each shape (7,).

        Raises:
            UnreachablePoseError: a pose has no IK solution on the branch (the message gives its index).
        """
        q = np.asarray(start, dtype=np.float64)
        path: list[Vector] = []
        for i, pose in enumerate(poses):
            solution = self.ik_solution(pose, seed=q, restarts=0, try_home=False)
            step = float(np.abs(solution.q - q).max())
            if not solution.success or ((i > 0 or not first_may_jump) and step > max_joint_step):
                target = np.asarray(pose, dtype=np.float64)
                raise UnreachablePoseError(
                    f"pose {i} of {len(poses)} (TCP at {np.round(target[:3, 3], 4).tolist()}) cannot be reached "
                    f"continuously from the previous one: residual {solution.position_error * 1000:.1f} mm / "
                    f"{math.degrees(solution.orientation_error):.1f} deg, joint step {step:.2f} rad; the path "
                    "runs into a joint limit or singularity, so start from another grasp or turn the other way",
                    field=f"poses[{i}]",
                )
            q = solution.q
            path.append(q)
        return path

    def follow_poses(
        self,
        poses: Sequence[ArrayLike],
        *,
        max_velocity: float = 0.5,
        tolerance: float = 0.005,
        settle_time: float = 1.0,
        max_joint_step: float = 0.5,
        **check: Unpack[CollisionCheck],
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
            max_joint_step: Largest joint change between consecutive poses, radians; a larger
                one means IK jumped to another arm configuration (the first pose may jump).
            check: What to check on the way (:class:`CollisionCheck`).

        Raises:
            UnreachablePoseError: a pose has no IK solution on the current branch (the message
                gives its index).
        """
        start = self.joint_positions()
        path = [start, *self.ik_path(poses, start, max_joint_step=max_joint_step)]
        return self._follow_joint_path(path, max_velocity, tolerance, settle_time, **check)

    def _follow_joint_path(
        self,
        path: list[Vector],
        max_velocity: float,
        tolerance: float,
        settle_time: float,
        *,
        collision_bodies: Sequence[int] = (),
        ignore_links: Collection[int] = (),
        stop_on_collision: bool = False,
        check_every: int = 4,
    ) -> MotionResult:
        if max_velocity <= 0:
            raise InvalidInputError(f"max_velocity must be positive, got {max_velocity}", field="max_velocity")
        dt = self.scene.time_step
        waypoints = np.asarray(path, dtype=np.float64)
        seg = np.abs(np.diff(waypoints, axis=0)).max(axis=1) if len(waypoints) > 1 else np.zeros(0)
        knots = np.concatenate([[0.0], np.cumsum(seg)])
        length = float(knots[-1])
        duration = max(QUINTIC_PEAK * length / max_velocity, 0.05)
        n_steps = max(1, math.ceil(duration / dt))
        found: dict[tuple[int, int], Contact] = {}
        steps = 0
        stopped = False
        total = n_steps + math.ceil(settle_time / dt)
        for k in range(1, total + 1):
            if k <= n_steps:
                s = quintic(k / n_steps) * length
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
