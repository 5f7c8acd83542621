"""The gripper: closing on a box, holding it through a lift and a screw motion, closing on nothing."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.se3 import invert
from service.planner.gripper import PANDA
from sim_harness.antipodal import HandModel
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


def _palm_face_behind_tcp(scene: Scene, robot: PandaRobot, y: float) -> float:
    """How far behind the TCP the simulated palm starts to touch, at ``y`` along the closing axis, metres.

    A 0.5 mm sphere on the TCP's approach axis (offset ``y`` along the closing axis; ``y = 0`` is
    between the open fingers) is moved back from 30 mm in 0.25 mm steps until ``panda_hand`` alone
    is within touching distance of it (Bullet's contact margin included: what the physics feels).
    """
    T, cid = robot.tcp_pose(), scene.client
    sphere = p.createCollisionShape(p.GEOM_SPHERE, radius=0.0005, physicsClientId=cid)
    probe = p.createMultiBody(0.0, sphere, -1, [0, 0, -1], physicsClientId=cid)
    try:
        for depth in np.arange(0.030, 0.045, 0.00025):
            centre = T[:3, 3] + T[:3, 1] * y - T[:3, 2] * depth
            p.resetBasePositionAndOrientation(probe, centre.tolist(), [0, 0, 0, 1], physicsClientId=cid)
            hits = p.getClosestPoints(robot.body, probe, 0.01, linkIndexA=robot.hand_link, physicsClientId=cid)
            if hits and min(h[8] for h in hits) <= 0.0:
                return float(depth) + 0.0005
        raise AssertionError("the probe never touched the palm")
    finally:
        p.removeBody(probe, physicsClientId=cid)


def test_the_palm_face_sits_where_the_hand_models_put_it(world: tuple[Scene, PandaRobot], robot: PandaRobot) -> None:
    # Oracle: the simulated hand's collision hull itself (franka_description's hand.obj, whose
    # lowest face is 0.066 m from the flange, 37.4 mm behind the TCP; with Bullet's contact margin
    # it touches about 36.5 mm behind it).
    # The finger joints' origin (0.0584 m, 45 mm behind the TCP), taken for the palm's face until
    # 2026-12-22, lies inside the housing.
    assert robot.move_to_pose(tcp([0.5, 0.0, 0.3])).reached
    robot.open_gripper(0.08)
    for y in (0.0, 0.03, -0.09):  # between the fingers, beside them, at the palm's end
        depth = _palm_face_behind_tcp(world[0], robot, y)
        assert depth == pytest.approx(HandModel().finger_depth, abs=0.0007)
        assert depth == pytest.approx(PANDA.finger_depth, abs=0.0007)
    assert HandModel().palm_height + HandModel().finger_depth == pytest.approx(PANDA.tcp_offset)


@pytest.mark.parametrize(("depth", "palm"), [(0.030, False), (0.042, True)])
def test_closing_says_whether_the_palm_is_on_the_object(
    world: tuple[Scene, PandaRobot], robot: PandaRobot, depth: float, palm: bool
) -> None:
    # The juice box is 0.105 m tall: a TCP 30 mm below its top leaves the palm 6.5 mm above it
    # (the hull touches 36.5 mm behind the TCP); 42 mm below puts the palm on it.
    scene, _ = world
    scene.spawn(get_object("juice_box"), (0.55, 0.0))
    top = float(scene.object_pose()[2, 3]) + 0.105 / 2
    grasp = tcp([0.55, 0.0, top - depth])  # closing across the 0.04 m side
    assert robot.move_to_pose(grasp @ tcp([0.0, 0.0, -0.1], np.eye(3))).reached
    robot.move_linear(grasp, collision_bodies=[scene.table_id])
    closed = robot.close_gripper(force=40.0)
    assert closed.palm_contact is palm and robot.palm_contact() is palm
    assert closed.left_contact and closed.right_contact
