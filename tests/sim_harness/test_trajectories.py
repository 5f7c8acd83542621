"""Motions: the quintic time scaling, a straight Cartesian move, stopping at the first collision."""

from __future__ import annotations

import numpy as np
import pytest

from screwmetric.errors import InvalidInputError
from sim_harness.robot import PandaRobot
from sim_harness.trajectories import QUINTIC_PEAK, quintic
from tests.sim_harness.conftest import tcp


def test_quintic_time_scaling_starts_and_ends_at_rest() -> None:
    # 10 s^3 - 15 s^4 + 6 s^5: 0 and 1 at the ends, 1/2 at the middle by symmetry, clipped outside.
    assert (quintic(0.0), quintic(0.5), quintic(1.0)) == (0.0, 0.5, 1.0)
    assert (quintic(-1.0), quintic(2.0)) == (0.0, 1.0)
    assert quintic(0.25) == pytest.approx(10 / 64 - 15 / 256 + 6 / 1024, abs=1e-15)
    # Its derivative 30 s^2 (1 - s)^2 is 0 at both ends and 30/16 = QUINTIC_PEAK at s = 1/2.
    h = 1e-6
    assert quintic(h) / h == pytest.approx(0.0, abs=1e-9) and (1.0 - quintic(1.0 - h)) / h == pytest.approx(0, abs=1e-9)
    assert (quintic(0.5 + h) - quintic(0.5 - h)) / (2 * h) == pytest.approx(QUINTIC_PEAK, rel=1e-8)


def test_move_linear_and_collision_check(robot: PandaRobot) -> None:
    robot.move_to_pose(tcp([0.5, -0.1, 0.2]))
    result = robot.move_linear(tcp([0.5, 0.1, 0.2]), collision_bodies=robot.default_collision_bodies())
    assert result.reached and not result.collided
    assert np.allclose(robot.tcp_pose()[:3, 3], [0.5, 0.1, 0.2], atol=0.002)
    # Driving the fingertips 2 cm into the table is reported.
    table = robot.scene.table_id
    result = robot.move_linear(tcp([0.5, 0.1, -0.02]), collision_bodies=[table], stop_on_collision=True)
    assert result.collided and {c.body for c in result.contacts} == {table}
    assert set(robot.finger_links) & {c.robot_link for c in result.contacts}
    assert robot.tcp_pose()[2, 3] > -0.015, "stopped at the first contact"


def test_a_motion_needs_a_positive_speed(robot: PandaRobot) -> None:
    with pytest.raises(InvalidInputError, match="max_velocity"):
        robot.move_joints(robot.joint_positions(), max_velocity=0.0)
