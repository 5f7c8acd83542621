"""The Panda's joints: lookup by name, the TCP frame convention, forward kinematics without moving."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.se3 import invert
from sim_harness.panda import HOME_Q, TCP_OFFSET
from sim_harness.robot import PandaRobot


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


def test_forward_kinematics_leaves_the_robot_where_it_is(robot: PandaRobot) -> None:
    # Turning joint 1 (the vertical base axis) by 90 degrees turns the TCP about z through the base.
    home = robot.tcp_pose()
    q = np.array(HOME_Q)
    q[0] += np.pi / 2
    turned = robot.forward_kinematics(q)
    assert np.allclose(turned[:3, 3], [-home[1, 3], home[0, 3], home[2, 3]], atol=1e-6)
    assert np.allclose(robot.joint_positions(), HOME_Q) and np.allclose(robot.tcp_pose(), home)
    with pytest.raises(InvalidInputError, match="7 finite"):
        robot.forward_kinematics([0.0] * 6)
