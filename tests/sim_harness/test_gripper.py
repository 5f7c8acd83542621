"""The gripper: closing on a box, holding it through a lift and a screw motion, closing on nothing."""

from __future__ import annotations

import numpy as np
import pytest

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.se3 import invert
from sim_harness.motion import rotation_angle, screw_motion_poses
from sim_harness.objects import get_object
from sim_harness.robot import PandaRobot
from sim_harness.scene import Scene
from tests.sim_harness.conftest import tcp


def test_gripper_closes_on_a_box_and_lifts_it(world: tuple[Scene, PandaRobot], robot: PandaRobot) -> None:
    scene, _ = world
    spec = get_object("juice_box")  # 0.063 x 0.04 x 0.105 m, 0.22 kg
    scene.spawn(spec, (0.55, 0.0))
    grasp = tcp([0.55, 0.0, 0.08])  # closing axis along world y, across the 0.04 m side
    assert robot.move_to_pose(grasp @ tcp([0.0, 0.0, -0.1], np.eye(3))).reached
    approach = robot.move_linear(grasp, collision_bodies=[scene.table_id, scene.require_object()])
    assert approach.reached and not approach.collided
    z0 = scene.object_pose()[2, 3]
    closed = robot.close_gripper(force=40.0)
    assert closed.contact and closed.left_contact and closed.right_contact
    assert closed.width == pytest.approx(0.04, abs=0.003)
    lift = grasp.copy()
    lift[2, 3] += 0.05
    assert robot.move_linear(lift).reached
    robot.hold(240)
    assert scene.object_pose()[2, 3] - z0 == pytest.approx(0.05, abs=0.003)
    assert all(robot.finger_contacts())
    # A screw motion with the object in the hand: 45 deg about the world x axis through it.
    T_rel = invert(robot.tcp_pose()) @ scene.object_pose()
    centre = scene.object_pose()[:3, 3]
    result = robot.follow_poses(screw_motion_poses(robot.tcp_pose(), [1, 0, 0], centre, np.radians(45), steps=15))
    assert result.reached
    robot.hold(120)
    drift = invert(T_rel) @ invert(robot.tcp_pose()) @ scene.object_pose()
    assert np.linalg.norm(drift[:3, 3]) < 0.005 and rotation_angle(np.eye(3), drift[:3, :3]) < np.radians(3)
    assert robot.open_gripper() == pytest.approx(0.08, abs=0.002)


def test_close_gripper_on_nothing_reports_no_contact(robot: PandaRobot) -> None:
    result = robot.close_gripper()
    assert not result.contact and result.width < 0.002
    assert robot.finger_contacts() == (False, False)  # nothing spawned
    with pytest.raises(InvalidInputError):
        robot.close_gripper(force=0.0)


def test_open_gripper_stops_at_the_asked_width(robot: PandaRobot) -> None:
    robot.close_gripper()
    assert robot.open_gripper(0.05) == pytest.approx(0.05, abs=1e-3)
    assert robot.finger_positions() == pytest.approx([0.025, 0.025], abs=5e-4)  # both fingers travel alike
    assert robot.open_gripper(0.2) == pytest.approx(0.08, abs=1e-3)  # capped at the stroke
