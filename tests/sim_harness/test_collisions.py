"""Collisions: the closest points of the robot's links to a body, signed, per link."""

from __future__ import annotations

import pytest

from sim_harness.robot import PandaRobot
from tests.sim_harness.conftest import tcp


def test_finger_distances_to_the_table_follow_the_hand_down(robot: PandaRobot) -> None:
    table = robot.scene.table_id
    heights, gaps = [], []
    for z in (0.04, 0.02):
        robot.set_joint_positions(robot.ik(tcp([0.5, 0.0, z])))
        fingers = [c for c in robot.collisions([table], margin=0.1) if c.robot_link in robot.finger_links]
        assert {c.robot_link for c in fingers} == set(robot.finger_links) and all(c.body == table for c in fingers)
        heights.append(robot.tcp_pose()[2, 3])
        gaps.append(min(c.distance for c in fingers))
        assert 0.0 < gaps[-1] < heights[-1], "the fingertips reach past the TCP, above the table"
        assert not robot.collisions([table]), "no link touches the table"
    # Lowering the hand (pointing down) lowers its fingertips as much.
    assert gaps[0] - gaps[1] == pytest.approx(heights[0] - heights[1], abs=5e-4)
    # 1 cm below the table top the fingers penetrate it; ignored links are not reported.
    robot.set_joint_positions(robot.ik(tcp([0.5, 0.0, -0.01])))
    inside = robot.collisions([table])
    assert {c.robot_link for c in inside} >= set(robot.finger_links) and min(c.distance for c in inside) < 0
    assert not set(robot.finger_links) & {
        c.robot_link for c in robot.collisions([table], ignore_links=robot.finger_links)
    }
    # The default bodies: the table, and the object once one is spawned.
    assert robot.default_collision_bodies() == (table,)
