"""The composed Panda: a new robot stands at home with the hand open."""

from __future__ import annotations

import numpy as np
import pytest

from sim_harness.panda import HOME_Q, MAX_OPENING
from sim_harness.robot import PandaRobot
from sim_harness.scene import Scene


def test_a_new_robot_stands_at_home_with_the_hand_open() -> None:
    with Scene(use_egl=False) as scene:
        robot = PandaRobot(scene)
        assert np.allclose(robot.joint_positions(), HOME_Q, atol=1e-12)
        assert robot.finger_width() == pytest.approx(MAX_OPENING, abs=1e-12)
        # panda.py: at home the TCP is at about (0.31, 0, 0.49), the hand pointing down.
        T = robot.tcp_pose()
        assert np.allclose(T[:3, 3], [0.31, 0.0, 0.49], atol=0.01) and T[2, 2] == pytest.approx(-1.0, abs=1e-6)
