"""Inverse kinematics of the Panda's TCP: PyBullet's damped least squares, refined and restarted.

:class:`PandaKinematics` adds :meth:`~PandaKinematics.ik_solution` (never raises; says whether it
succeeded) and :meth:`~PandaKinematics.ik` (raises :class:`~sim_harness.errors.UnreachablePoseError`)
to the joints of :class:`~sim_harness.joints.PandaJoints`. Targets are TCP poses ``T_base,TCP``
(:mod:`sim_harness.panda`); PyBullet solves for the flange, ``T_base,TCP @ inv(T_HAND_TCP)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pybullet as p
from numpy.typing import ArrayLike, NDArray

from screwmetric.geometry.se3 import invert, pose_from_matrix, validate_transform
from sim_harness.errors import UnreachablePoseError
from sim_harness.joints import PandaJoints
from sim_harness.motion import rotation_angle
from sim_harness.panda import HOME_Q, T_HAND_TCP
from sim_harness.scene import Scene

Matrix = NDArray[np.float64]
Vector = NDArray[np.float64]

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


class PandaKinematics(PandaJoints):
    """IK for the TCP of the Panda's joints (restarts drawn from a generator seeded 0)."""

    def __init__(self, scene: Scene) -> None:
        """Look the joints up (:class:`PandaJoints`) and seed the restart generator."""
        super().__init__(scene)
        self._ik_range = [u - lo for lo, u in zip(self._movable_lower, self._movable_upper, strict=True)]
        self._rng = np.random.default_rng(0)

    def reseed(self, seed: int | Sequence[int]) -> None:
        """Start the IK's restart generator afresh from ``seed`` (a study seeds it per trial)."""
        self._rng = np.random.default_rng(seed)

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
            try_home: Also start from :data:`~sim_harness.panda.HOME_Q` when the seed fails.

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
                    "lowerLimits": self._movable_lower,
                    "upperLimits": self._movable_upper,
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
