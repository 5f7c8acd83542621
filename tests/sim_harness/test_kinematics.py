"""Inverse kinematics of the TCP: a reachable pose is solved within tolerance, an unreachable one says so."""

from __future__ import annotations

import numpy as np
import pytest

from screwmetric.errors import InvalidTransformError
from screwmetric.geometry.screw import rodrigues
from sim_harness.errors import UnreachablePoseError
from sim_harness.motion import rotation_angle
from sim_harness.panda import HOME_Q
from sim_harness.robot import PandaRobot
from tests.sim_harness.conftest import DOWN, tcp


def test_ik_reaches_a_reachable_pose(robot: PandaRobot) -> None:
    target = tcp([0.55, 0.1, 0.15], DOWN @ rodrigues([0, 0, 1], 0.5))
    solution = robot.ik_solution(target)
    assert solution.success and solution.position_error < 1e-3 and solution.orientation_error < np.radians(0.5)
    assert np.all(solution.q >= robot.lower) and np.all(solution.q <= robot.upper)
    reached = robot.forward_kinematics(solution.q)
    assert np.allclose(reached[:3, 3], target[:3, 3], atol=1e-3)
    assert np.allclose(robot.joint_positions(), HOME_Q), "IK must not move the robot"
    result = robot.move_to_pose(target)
    assert result.reached and not result.collided
    T = robot.tcp_pose()
    assert np.linalg.norm(T[:3, 3] - target[:3, 3]) < 0.005
    assert rotation_angle(T[:3, :3], target[:3, :3]) < np.radians(3.0)


def test_unreachable_pose_raises(robot: PandaRobot) -> None:
    with pytest.raises(UnreachablePoseError, match="closer to the base"):
        robot.ik(tcp([1.5, 0.0, 0.3]))
    assert not robot.ik_solution(tcp([1.5, 0.0, 0.3]), restarts=0).success
    with pytest.raises(InvalidTransformError):
        robot.ik(np.eye(3))
