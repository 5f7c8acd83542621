"""Loads on the simulated object (issue #14): the statics they must produce, what the plan is told, the tasks."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pybullet as p
import pytest

from screwmetric.geometry.obb import OrientedBox
from screwmetric.geometry.screw import screw_transform
from sim_harness.loaded_tasks import CONTENTS_DROP, CONTENTS_OFFSET, RESIST_TORQUE, WALL_PUSH, loaded_task
from sim_harness.loads import G, ObjectLoad
from sim_harness.objects import ObjectSpec
from sim_harness.scene import Scene

BOX = ObjectSpec("test_box", "box", (0.10, 0.06, 0.20), 0.4, 0.8)


@pytest.fixture(scope="module")
def scene() -> Iterator[Scene]:
    with Scene() as s:
        yield s


def _turn(T: np.ndarray, yaw: float, shift: tuple[float, float, float]) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    out = np.eye(4)
    out[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    out[:3, 3] = shift
    return out @ T


def test_the_plan_is_told_the_whole_mass_its_centre_and_the_wrench_in_the_base_frame():
    # Hand-worked: a 1 kg body with 1 kg at (0.1, 0, 0) in {B}: the centre of mass is halfway,
    # (0.05, 0, 0) in {B}. {B} is turned 90 degrees about z and moved to (0.5, 0, 0.1).
    T = _turn(np.eye(4), np.pi / 2, (0.5, 0.0, 0.1))
    load = ObjectLoad.in_base(T, contents_mass=1.0, contents_at=[0.5, 0.1, 0.1], force=[0, 2, 0], torque=[0, 0, -1])
    np.testing.assert_allclose(load.contents_point, [0.1, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(load.force, [2.0, 0.0, 0.0], atol=1e-12)  # base +y is {B}'s +x
    req = load.request_load(T, body_mass=1.0)
    assert req["mass"] == pytest.approx(2.0)
    np.testing.assert_allclose(req["com"], [0.5, 0.05, 0.1], atol=1e-12)
    np.testing.assert_allclose(req["force"], [0.0, 2.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(req["point"], [0.5, 0.0, 0.1], atol=1e-12)  # the body origin by default
    np.testing.assert_allclose(req["torque"], [0.0, 0.0, -1.0], atol=1e-12)
    # The load is fixed to the body: after the body turns, the plan is told the turned load.
    T2 = _turn(T, -np.pi / 2, (0.0, 0.0, 0.0))
    np.testing.assert_allclose(load.request_load(T2, 1.0)["force"], [2.0, 0.0, 0.0], atol=1e-12)
    assert "force" not in ObjectLoad(contents_mass=0.3).request_load(T, 1.0)


def test_contents_weigh_on_the_table_where_they_sit(scene):
    # Statics, the oracle: the table carries (m_b + m_c) g, and its centre of pressure is the
    # centre of mass, x = m_c x_c / (m_b + m_c) in {B}.
    scene.spawn(BOX, (0.55, 0.0), 0.0)
    scene.object_load = ObjectLoad(contents_mass=0.6, contents_point=(0.03, 0.0, -0.05))
    scene.step(240)
    contacts = p.getContactPoints(scene.object_id, scene.table_id, physicsClientId=scene.client)
    normal = np.array([c[9] for c in contacts])
    where = np.array([c[6] for c in contacts])
    assert normal.sum() == pytest.approx(1.0 * G, rel=0.02)
    centre = scene.object_pose()[:3, 3]
    pressure_x = float(normal @ (where[:, 0] - centre[0])) / normal.sum()
    assert pressure_x == pytest.approx(0.6 * 0.03 / 1.0, abs=0.002)
    scene.remove_object()
    assert scene.object_load is None  # a load belongs to its object


def test_the_task_wrench_acts_only_while_engaged(scene):
    # A torque of 0.3 N m about z on the box standing on the table, for 10 steps. Newton's law
    # bounds its spin: friction only slows it, and the table's friction torque is at most
    # sqrt(2) mu N r_max (r_max: the footprint's half-diagonal; Bullet's friction is a pyramid,
    # mu N along each of two directions), so
    # (tau - sqrt(2) mu N r_max) t / I_zz <= omega_z <= tau t / I_zz, with I_zz = m (a^2 + b^2) / 12.
    scene.spawn(BOX, (0.55, 0.0), 0.0)
    tau, steps = 0.3, 10
    scene.object_load = ObjectLoad(torque=(0.0, 0.0, tau))
    scene.step(steps)
    assert np.linalg.norm(scene.object_velocity()[1]) < 1e-3  # not engaged: nothing turns it
    with scene.engaged_load():
        scene.step(steps)
    t = steps * scene.time_step
    inertia = BOX.mass * (0.10**2 + 0.06**2) / 12
    friction = np.sqrt(2) * 0.8 * 1.0 * BOX.mass * G * np.hypot(0.05, 0.03)  # object mu x table mu (1.0)
    omega = scene.object_velocity()[1][2]
    assert (tau - friction) * t / inertia <= omega <= tau * t / inertia * 1.001
    scene.remove_object()


def _box() -> OrientedBox:
    return OrientedBox(np.array([0.5, 0.0, 0.105]), np.eye(3), np.array([0.16, 0.06, 0.21]))


def test_a_heavy_pour_carries_its_contents_at_one_end_low():
    box = _box()
    task, load = loaded_task("pour_heavy", box, np.eye(4), -1, body_mass=0.4)
    assert task.name == "pour_heavy" and task.angle == pytest.approx(np.pi / 2)
    assert load.contents_mass == pytest.approx(1.1 - 0.4)
    expected = box.center + np.array([-CONTENTS_OFFSET * 0.16, 0.0, -CONTENTS_DROP * 0.21])
    np.testing.assert_allclose(load.contents_point, expected, atol=1e-12)
    assert not load.has_wrench


def test_the_resisting_torque_opposes_the_screw_turn():
    task, load = loaded_task("screw_resist", _box(), np.eye(4), 1, body_mass=0.4)
    assert float(np.asarray(load.torque) @ task.axis) * np.sign(task.angle) == pytest.approx(-RESIST_TORQUE)


def test_the_wall_pushes_back_on_the_top_as_it_tips():
    # The oracle is the motion itself: turn the box a little about the task's screw and see where
    # the top centre goes; the push must point against that.
    box = _box()
    task, load = loaded_task("pivot_wall", box, np.eye(4), 1, body_mass=0.4)
    top = box.center + np.array([0.0, 0.0, 0.105])
    np.testing.assert_allclose(load.force_point, top, atol=1e-12)
    moved = screw_transform(task.axis, task.point, 0.05) @ np.append(top, 1.0)
    step = moved[:3] - top
    push = np.asarray(load.force)
    assert np.linalg.norm(push) == pytest.approx(WALL_PUSH)
    assert push[2] == 0.0 and float(push @ step) < -0.9 * WALL_PUSH * np.linalg.norm(step)
