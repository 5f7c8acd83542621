"""The feasibility check walks every waypoint execution drives through (sim_harness.execute.feasible)."""

from __future__ import annotations

import numpy as np
import pytest

from screwmetric.geometry.obb import OrientedBox
from sim_harness.collisions import Contact
from sim_harness.execute import feasible, hover_pose
from sim_harness.kinematics import IKSolution
from sim_harness.motion import line_poses
from sim_harness.tasks import make_task
from tests.sim_harness.conftest import tcp

#: A 16 x 6 x 21 cm box in reach, and a top-down grasp 2.5 cm below its top from 10 cm above.
BOX = OrientedBox(np.array([0.55, 0.05, 0.105]), np.eye(3), np.array([0.16, 0.06, 0.21]))
GRASP = tcp([0.55, 0.05, 0.21 - 0.025])
PREGRASP = tcp([0.55, 0.05, 0.21 - 0.025 + 0.10])


def _lift_line(task):
    lifted = GRASP.copy()
    lifted[2, 3] += task.lift
    return line_poses(GRASP, lifted)


@pytest.mark.parametrize(
    "line",
    [
        lambda task: line_poses(hover_pose(PREGRASP, task), PREGRASP),  # the descent to the pre-grasp
        lambda task: line_poses(PREGRASP, GRASP),  # the approach
        _lift_line,  # the lift
    ],
    ids=["descent", "approach", "lift"],
)
def test_a_waypoint_between_reachable_ends_that_ik_cannot_follow_makes_the_grasp_infeasible(robot, monkeypatch, line):
    task = make_task("pour", BOX)
    assert feasible(robot, GRASP, PREGRASP, task) is not None  # the oracle: every waypoint is reachable
    poses = line(task)
    assert len(poses) >= 3
    blocked = poses[len(poses) // 2]  # a middle waypoint: both ends of its line stay reachable
    solve = robot.ik_solution

    def fault(pose, **kwargs):  # a joint limit or singularity on the way, injected
        if np.allclose(pose, blocked):
            seed = kwargs.get("seed")
            return IKSolution(np.asarray(seed if seed is not None else robot.joint_positions()), 0.05, 0.0, False)
        return solve(pose, **kwargs)

    monkeypatch.setattr(robot, "ik_solution", fault)
    assert feasible(robot, GRASP, PREGRASP, task) is None


def test_a_turn_that_drives_the_arm_into_the_table_makes_the_grasp_infeasible(robot, monkeypatch):
    # The pour's 90 degrees, the table reported touched near the turn's middle only: a hand that
    # swings down into the table there (what the motors cannot drive through)
    from sim_harness.execute import _task_poses

    task = make_task("pour", BOX)
    assert feasible(robot, GRASP, PREGRASP, task) is not None
    lifted = GRASP.copy()
    lifted[2, 3] += task.lift
    middle = _task_poses(lifted, task)[len(_task_poses(lifted, task)) // 2]
    touch = robot.collisions

    def fault(bodies, **kwargs):
        near = np.linalg.norm(robot.tcp_pose()[:3, 3] - middle[:3, 3]) < 0.03
        if near and robot.scene.table_id in bodies:
            return (Contact(robot.scene.table_id, 8, -0.001),)
        return touch(bodies, **kwargs)

    monkeypatch.setattr(robot, "collisions", fault)
    assert feasible(robot, GRASP, PREGRASP, task) is None
