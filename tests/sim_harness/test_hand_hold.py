"""The simulated hand holds what the metric's soft fingers hold (sim_harness.hand_hold, gripper).

Oracles: Bullet's rule for combining a contact's spinning friction, worked by hand; the metric's
soft-finger torsion limit ``2 mu e_r F`` and the jaws' couple ``mu F w`` (DESIGN.md section 4); a
friction limit proportional to the squeeze.
"""

from __future__ import annotations

import pytest

from sim_harness.gripper import FINGER_SPINNING_FRICTION, pad_torsion_radius
from sim_harness.hand_hold import held_torque


def test_the_pads_torsion_radius_by_bullet_s_rule():
    # s = s_pad mu_obj + s_obj mu_pad = 0.01 * 0.5 + 0.001 * 1.0 = 0.006 m; mu = 0.5: e_r = 0.012 m
    assert FINGER_SPINNING_FRICTION == 0.01
    assert pad_torsion_radius(0.5, 0.001) == pytest.approx(0.012)
    assert pad_torsion_radius(0.8, 0.0) == pytest.approx(0.01)


@pytest.fixture(scope="module")
def held(world):
    scene, robot = world
    return {
        (force, axis): held_torque(scene, robot, "cracker_box", force, axis)
        for force in (20.0, 40.0)
        for axis in ("closing", "approach")
    }


def test_the_pads_hold_about_the_metric_s_torsion(held):
    # with the pads' spinning friction at 1.0 (before 2026-12-21) the box held past 5 N m, 12x this
    for force in (20.0, 40.0):
        r = held[(force, "closing")]
        assert 0.8 * r.metric <= r.held <= 2.0 * r.metric, r
    assert held[(40.0, "closing")].held >= 1.4 * held[(20.0, "closing")].held  # more squeeze, more torsion


def test_the_jaws_couple_holds_about_friction_times_width(held):
    for force in (20.0, 40.0):
        r = held[(force, "approach")]
        assert 0.9 * r.metric <= r.held <= 2.5 * r.metric, r
