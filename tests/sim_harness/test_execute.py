"""The feasibility check walks every waypoint execution drives through (sim_harness.execute.feasible),
the later segments of a sequence's run included, and a pose the wrist cannot turn to is driven as its twin."""

from __future__ import annotations

import numpy as np
import pytest

from screwmetric.geometry.obb import OrientedBox
from sim_harness.collisions import Contact
from sim_harness.execute import carried_poses, feasible, first_feasible, hover_pose
from sim_harness.kinematics import IKSolution
from sim_harness.motion import line_poses
from sim_harness.tasks import make_task
from tests.sim_harness.conftest import tcp

#: A 16 x 6 x 21 cm box in reach, and a top-down grasp 2.5 cm below its top from 10 cm above.
BOX = OrientedBox(np.array([0.55, 0.05, 0.105]), np.eye(3), np.array([0.16, 0.06, 0.21]))
GRASP = tcp([0.55, 0.05, 0.21 - 0.025])
PREGRASP = tcp([0.55, 0.05, 0.21 - 0.025 + 0.10])


def _refused(robot, kwargs):
    """What IK answers at a joint limit or singularity: no solution, left at its seed."""
    seed = kwargs.get("seed")
    return IKSolution(np.asarray(seed if seed is not None else robot.joint_positions()), 0.05, 0.0, False)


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
            return _refused(robot, kwargs)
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


def test_the_hand_carries_a_later_segment_from_where_the_one_before_ended():
    # oracle: the rigid motions composed, each segment's lift then its turn about its lifted screw
    # (sequences._turn, built on screwmetric's screw_transform, not on the waypoints)
    from sim_harness.sequences import _turn, carried, sequence_segments

    first, second = carried(sequence_segments("pivot_pour", BOX))
    alone = carried_poses(GRASP, [first])
    both = carried_poses(GRASP, [first, second])
    np.testing.assert_allclose(alone[-1], _turn(first) @ GRASP, atol=1e-9)
    np.testing.assert_allclose(both[-1], _turn(second) @ _turn(first) @ GRASP, atol=1e-9)
    assert all(np.allclose(a, b) for a, b in zip(alone, both, strict=False))  # the first segment's poses lead
    lift_end = both[len(alone) - 1].copy()
    lift_end[2, 3] += second.lift  # the pour's lift: straight up from where the pivot ended
    assert any(np.allclose(pose, lift_end) for pose in both[len(alone) :])


def test_a_later_segment_the_arm_cannot_follow_makes_the_grasp_infeasible(robot, monkeypatch):
    from sim_harness.sequences import carried, sequence_segments

    first, second = carried(sequence_segments("pivot_pour", BOX))
    assert feasible(robot, GRASP, PREGRASP, first, then=[second]) is not None  # the oracle: it all follows
    alone = carried_poses(GRASP, [first])
    later = carried_poses(GRASP, [first, second])[len(alone) :]
    blocked = later[len(later) // 2]  # the middle of the pour, after the pivot
    solve = robot.ik_solution

    def fault(pose, **kwargs):
        if np.allclose(pose, blocked):
            return _refused(robot, kwargs)
        return solve(pose, **kwargs)

    monkeypatch.setattr(robot, "ik_solution", fault)
    assert feasible(robot, GRASP, PREGRASP, first) is not None  # the pivot alone is still fine
    assert feasible(robot, GRASP, PREGRASP, first, then=[second]) is None


def test_a_pose_whose_wrist_cannot_turn_there_is_driven_as_its_twin(robot, monkeypatch):
    task = make_task("pour", BOX)
    solve = robot.ik_solution
    x_axis = GRASP[:3, 0]

    def fault(pose, **kwargs):  # joint 7 at its limit for every pose with the planned wrist
        if np.asarray(pose)[:3, 0] @ x_axis > 0.99:
            return _refused(robot, kwargs)
        return solve(pose, **kwargs)

    monkeypatch.setattr(robot, "ik_solution", fault)
    assert first_feasible(robot, [(GRASP, PREGRASP)], task, twins=False) is None
    chosen = first_feasible(robot, [(GRASP, PREGRASP)], task)
    assert chosen is not None and chosen.twin and chosen.index == 0
    # the same grasp: the same approach and centre, the fingertips (centre -+ w/2 along y) swapped
    np.testing.assert_allclose(chosen.grasp[:3, 2], GRASP[:3, 2])
    np.testing.assert_allclose(chosen.grasp[:3, 3], GRASP[:3, 3])
    np.testing.assert_allclose(chosen.grasp[:3, 3] + 0.03 * chosen.grasp[:3, 1], GRASP[:3, 3] - 0.03 * GRASP[:3, 1])
    np.testing.assert_allclose(chosen.pregrasp[:3, 3], PREGRASP[:3, 3])
    assert np.linalg.det(chosen.grasp[:3, :3]) == pytest.approx(1.0)


def test_a_feasible_pose_is_driven_as_planned(robot):
    chosen = first_feasible(robot, [(GRASP, PREGRASP)], make_task("pour", BOX))
    assert chosen is not None and not chosen.twin
    np.testing.assert_array_equal(chosen.grasp, GRASP)
