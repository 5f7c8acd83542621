"""The harness's Panda numbers agree with the URDF it simulates and with the service's model of the hand."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
from screwgrasp_client import GraspClient

from screwmetric.geometry.synthetic import box_scene
from sim_harness.objects import MAX_GRASP_WIDTH
from sim_harness.panda import MAX_OPENING, OPENING_CLEARANCE, T_HAND_TCP, TCP_OFFSET
from sim_harness.robot import PandaRobot


def test_the_opening_is_the_urdf_stroke(robot: PandaRobot) -> None:
    """Both prismatic finger joints travel 0 to 0.04 m: the opening is the sum of their upper limits."""
    limits = [p.getJointInfo(robot.body, j, physicsClientId=robot.scene.client)[8:10] for j in robot.finger_joints]
    assert [lo for lo, _ in limits] == [0.0, 0.0]
    assert sum(hi for _, hi in limits) == pytest.approx(MAX_OPENING, abs=1e-12)
    assert pytest.approx(MAX_OPENING - OPENING_CLEARANCE) == MAX_GRASP_WIDTH
    np.testing.assert_array_equal(T_HAND_TCP[:3, 3], [0.0, 0.0, TCP_OFFSET])


def test_the_service_plans_for_the_same_hand(base_url: str) -> None:
    scene = box_scene(n=3000, seed=5)
    with GraspClient(base_url) as client:
        plan = client.plan(
            scene.points,
            screw_axis=scene.screw.l,
            screw_point=scene.edge_mid,
            env_contacts=[(e.point, e.normal) for e in scene.env],
            max_poses=3,
        )
    gripper = plan.raw["gripper"]
    assert gripper["max_opening"] == MAX_OPENING
    assert gripper["tcp_offset"] == TCP_OFFSET
    assert all(pose.width <= MAX_OPENING for pose in plan.poses)
