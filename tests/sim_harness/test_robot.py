"""The Panda: joint lookup, TCP convention, IK, motions, the gripper, and screw motions."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pybullet as p
import pytest

from screwmetric.errors import InvalidInputError, InvalidTransformError
from screwmetric.geometry.se3 import invert, validate_transform
from sim_harness.errors import UnreachablePoseError
from sim_harness.motion import interpolate_poses, rodrigues, rotation_angle, screw_motion_poses
from sim_harness.objects import get_object
from sim_harness.robot import HOME_Q, TCP_OFFSET, PandaRobot
from sim_harness.scene import Scene

DOWN = np.diag([1.0, -1.0, -1.0])


def tcp(position: list[float], rotation: np.ndarray = DOWN) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = rotation
    t[:3, 3] = position
    return t


@pytest.fixture(scope="module")
def world() -> Iterator[tuple[Scene, PandaRobot]]:
    with Scene() as scene:
        yield scene, PandaRobot(scene)


@pytest.fixture
def robot(world: tuple[Scene, PandaRobot]) -> PandaRobot:
    scene, panda = world
    scene.remove_object()
    panda.reset_home()
    return panda


def test_joints_are_found_by_name(robot: PandaRobot) -> None:
    names = [p.getJointInfo(robot.body, j, physicsClientId=robot.scene.client)[1].decode() for j in robot.arm_joints]
    assert names == [f"panda_joint{i}" for i in range(1, 8)]
    hand = p.getJointInfo(robot.body, robot.hand_link, physicsClientId=robot.scene.client)[12].decode()
    assert hand == "panda_hand"
    assert len(robot.finger_joints) == 2 and robot.finger_width() == pytest.approx(0.08)
    assert np.allclose(robot.joint_positions(), HOME_Q)


def test_tcp_frame_convention(robot: PandaRobot) -> None:
    """Fingers slide along the hand's y, the hand's z points out of the flange, TCP 0.1034 m out."""
    cid = robot.scene.client
    hand = robot.hand_pose()
    T = robot.tcp_pose()
    assert np.allclose(T[:3, :3], hand[:3, :3])
    assert np.allclose(T[:3, 3], hand[:3, 3] + TCP_OFFSET * hand[:3, 2])
    fingers = [
        invert(hand) @ np.r_[p.getLinkState(robot.body, link, computeForwardKinematics=True, physicsClientId=cid)[4], 1]
        for link in robot.finger_links
    ]
    # Open 0.08: the finger frames sit at y = +-0.04 and 0.0584 m out along z, x = 0.
    assert np.allclose(fingers[0][:3], [0.0, 0.04, 0.0584], atol=1e-6)
    assert np.allclose(fingers[1][:3], [0.0, -0.04, 0.0584], atol=1e-6)
    # The flange (link 7 to hand) lies behind the hand frame along -z: z points away from the arm.
    link7 = p.getLinkState(robot.body, robot.arm_joints[-1], computeForwardKinematics=True, physicsClientId=cid)[4]
    assert (invert(hand) @ np.r_[link7, 1])[2] < 0
    # At home the hand points down.
    assert T[2, 2] == pytest.approx(-1.0, abs=1e-3)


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
    with pytest.raises(InvalidInputError):
        robot.close_gripper(force=0.0)


def test_screw_motion_poses() -> None:
    T0 = tcp([0.5, 0.1, 0.3], DOWN @ rodrigues([0, 0, 1], 0.3))
    axis, point, angle = np.array([0.0, 0.6, 0.8]), np.array([0.55, 0.0, 0.1]), np.radians(70)
    poses = screw_motion_poses(T0, axis, point, angle, steps=10)
    assert len(poses) == 11 and np.allclose(poses[0], T0)
    for T in poses:
        validate_transform(T)
    R = rodrigues(axis, angle)
    assert np.allclose(poses[-1][:3, :3], R @ T0[:3, :3])
    assert np.allclose(poses[-1][:3, 3], R @ (T0[:3, 3] - point) + point)
    # Points on the axis stay fixed; the angle grows linearly.
    moved = poses[5] @ invert(T0)
    assert np.allclose(moved[:3, :3] @ (point + 0.3 * axis) + moved[:3, 3], point + 0.3 * axis)
    assert rotation_angle(T0[:3, :3], poses[5][:3, :3]) == pytest.approx(angle / 2)
    # Pitch: translation along the axis of pitch * angle.
    pitched = screw_motion_poses(T0, axis, point, angle, pitch=0.02, steps=4)
    assert np.allclose(pitched[-1][:3, 3] - poses[-1][:3, 3], 0.02 * angle * axis)
    with pytest.raises(InvalidInputError):
        screw_motion_poses(T0, [0, 0, 0], point, angle)
    with pytest.raises(InvalidInputError):
        screw_motion_poses(T0, axis, point, angle, steps=0)


def test_interpolate_poses_is_straight() -> None:
    a = tcp([0.4, -0.1, 0.3])
    b = tcp([0.6, 0.1, 0.1], DOWN @ rodrigues([0, 0, 1], 1.0))
    path = interpolate_poses(a, b, 8)
    assert np.allclose(path[0], a) and np.allclose(path[-1], b)
    assert np.allclose(path[4][:3, 3], [0.5, 0.0, 0.2])
    assert rotation_angle(a[:3, :3], path[4][:3, :3]) == pytest.approx(0.5)
