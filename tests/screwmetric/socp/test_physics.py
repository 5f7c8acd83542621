"""Physics the metric must show, with worked examples computed by hand."""

import numpy as np
import pytest

from screwmetric.socp import MetricParams, SolveStatus, make_instance, solve_fast, solve_reference
from screwmetric.socp.sampling import random_instances

WIDTH = 0.06  # jaw separation, metres
N1, N2 = [0.0, 1.0, 0.0], [0.0, -1.0, 0.0]  # inward normals on the -y and +y faces


def grasp(x, z, l, env=None, env_n=None):
    return make_instance([x, -WIDTH / 2, z], N1, [x, WIDTH / 2, z], N2, l, env, env_n)


@pytest.mark.parametrize("solve", [solve_fast, solve_reference])
def test_worked_example_twist_about_the_grasp_axis(solve):
    # l along the grasp axis, grasp at the centre of mass: only finger torsion turns the object.
    # Each finger carries half the weight tangentially (2.4525 N) at f = f_max = 30 N, so
    # tau_i = e_r * sqrt((mu f_max)^2 - 2.4525^2) and eta = 2 tau_i.
    result = solve(grasp(0.0, 0.0, [0, 1, 0]))
    expected = 2 * 0.01 * np.sqrt(9.0**2 - (0.5 * 9.81 / 2) ** 2)
    assert result.status == SolveStatus.OPTIMAL
    assert result.eta == pytest.approx(expected, abs=1e-6)  # 0.173188 N m


@pytest.mark.parametrize("solve", [solve_fast, solve_reference])
def test_worked_example_turn_about_a_horizontal_axis(solve):
    # l = x, perpendicular to the grasp axis: the fingers push opposite tangential forces u1, u2
    # along z with u1 + u2 = M g; eta = (w / 2)(u2 - u1) is largest at u2 = mu f_max = 9 N,
    # u1 = M g - 9 N, so eta = 0.03 * (18 - 4.905) = 0.39285 N m.
    result = solve(grasp(0.0, 0.0, [1, 0, 0]))
    assert result.eta == pytest.approx(0.03 * (18.0 - 0.5 * 9.81), abs=1e-6)
    # Without gravity the couple is symmetric: eta = w mu f_max = 0.54 N m.
    weightless = solve(grasp(0.0, 0.0, [1, 0, 0]), MetricParams(mass=0.0))
    assert weightless.eta == pytest.approx(WIDTH * 0.3 * 30.0, abs=1e-6)


def pivot_instance(x, z, extents=(0.1, WIDTH, 0.2)):
    """Grasp at (x, z) on the +/-y faces; pivot about the bottom edge at x = +dx/2 (along +y)."""
    dx, dy, dz = extents
    env = np.array([[dx / 2, -dy / 2, -dz / 2], [dx / 2, dy / 2, -dz / 2]])
    env_n = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    return grasp(x, z, [0, 1, 0], env, env_n)


def test_pivot_grasp_farther_from_the_edge_has_larger_eta():
    # Points on the diagonal of the contact face from the pivot edge to the opposite top corner.
    ts = np.linspace(0.05, 0.95, 10)
    etas = []
    for t in ts:
        x, z = 0.05 - 0.1 * t, -0.1 + 0.2 * t
        result = solve_fast(pivot_instance(x, z))
        assert result.status.is_feasible
        etas.append(result.eta)
    assert np.all(np.diff(etas) > 0), etas
    # And along the face height at fixed x.
    low, high = solve_fast(pivot_instance(0.0, -0.08)), solve_fast(pivot_instance(0.0, 0.08))
    assert high.eta > low.eta


def test_small_torsion_radius_makes_off_com_grasps_infeasible():
    # l along the x face normal (perpendicular to the grasp axis y): the fingers' torsion must
    # carry gravity's moment about the grasp axis, M g d, which e_r = 0.01 m caps at
    # 2 e_r sqrt((mu f_max)^2 - (M g / 2)^2) = 0.173 N m, i.e. d <= 3.5 cm.
    params = MetricParams()
    assert solve_fast(grasp(0.0, 0.0, [1, 0, 0]), params).status.is_feasible
    assert solve_fast(grasp(0.03, 0.0, [1, 0, 0]), params).status.is_feasible
    for d in (0.04, 0.06, 0.08):
        for solve in (solve_fast, solve_reference):
            assert solve(grasp(d, 0.0, [1, 0, 0]), params).status == SolveStatus.INFEASIBLE
    # A larger torsion radius holds the same off-centre grasp.
    assert solve_fast(grasp(0.06, 0.0, [1, 0, 0]), MetricParams(e_r=0.03)).status.is_feasible
    # Offsets along gravity (straight above the centre of mass) add no moment.
    assert solve_fast(grasp(0.0, 0.09, [1, 0, 0]), params).status.is_feasible


def test_eta_falls_as_mass_rises():
    masses = (0.1, 0.3, 0.5, 0.8, 1.2)
    for inst in (grasp(0.01, 0.02, [1, 0, 0]), grasp(0.0, 0.0, [0, 1, 0]), grasp(0.0, -0.05, [0.6, 0.0, 0.8])):
        etas = [solve_fast(inst, MetricParams(mass=m)).eta for m in masses]
        assert all(e is not None for e in etas)
        assert np.all(np.diff(etas) < 0), etas
    # Over random screws and grasps without environment contacts: wherever gravity's moment
    # about the grasp, ((com - c) x g) . l, does not help the motion, eta never rises with mass,
    # and a pair that is infeasible stays infeasible when heavier.
    checked = helped_and_rose = 0
    for s in random_instances(150, seed=21):
        if s.instance.n_env:
            continue
        results = [solve_fast(s.instance, MetricParams(mass=m)) for m in masses]
        etas = [r.eta for r in results if r.eta is not None]
        gravity_help = np.cross(-s.instance.contacts.mean(0), [0.0, 0.0, -9.81]) @ s.instance.direction
        if gravity_help <= 0:
            checked += 1
            assert np.all(np.diff(etas) <= 1e-7), etas
            feasible = [r.status.is_feasible for r in results]
            assert feasible == sorted(feasible, reverse=True)
        elif np.any(np.diff(etas) > 1e-7):
            helped_and_rose += 1
    assert checked >= 30
    # Where the weight turns the object the way the task wants, a heavier object helps.
    assert helped_and_rose > 0


def test_table_contacts_let_weight_add_friction():
    # With the pivot edge's ends on the table, the object's weight loads those contacts and
    # their friction (mu_env g_k) can balance larger finger forces, so for grasps far from the
    # edge eta *rises* with mass -- a property of the SOCP as specified (docs/socp.md).
    far = pivot_instance(-0.04, 0.09)
    etas = [solve_fast(far, MetricParams(mass=m)).eta for m in (0.1, 0.5, 1.0)]
    assert np.all(np.diff(etas) > 0), etas
    # Near the edge gravity's moment wins and eta falls, below zero.
    near = pivot_instance(0.04, -0.09)
    etas = [solve_fast(near, MetricParams(mass=m)).eta for m in (0.1, 0.5, 1.0)]
    assert np.all(np.diff(etas) < 0) and etas[-1] < 0, etas


def test_without_env_eta_depends_only_on_direction():
    # A pure couple: flipping l flips nothing in the feasible set but the sign of what is
    # asked, and a symmetric grasp turns both ways equally.
    a = solve_fast(grasp(0.0, 0.0, [1, 0, 0]))
    b = solve_fast(grasp(0.0, 0.0, [-1, 0, 0]))
    assert a.eta == pytest.approx(b.eta, abs=1e-7)


def test_heavy_object_is_infeasible():
    # Friction 2 * mu * f_max = 18 N cannot hold 3 kg (29.4 N).
    assert solve_fast(grasp(0.0, 0.0, [1, 0, 0]), MetricParams(mass=3.0)).status == SolveStatus.INFEASIBLE


@pytest.mark.parametrize("solve", [solve_fast, solve_reference])
def test_a_resisting_torque_about_the_task_direction_costs_exactly_itself(solve):
    # eta is a free variable of the moment balance: a load -tau_r l shifts it by tau_r and
    # changes nothing else, so the worked example's 0.39285 N m becomes 0.39285 - 0.1.
    loaded = solve(grasp(0.0, 0.0, [1, 0, 0]), MetricParams(external_torque=(-0.1, 0.0, 0.0)))
    assert loaded.eta == pytest.approx(0.03 * (18.0 - 0.5 * 9.81) - 0.1, abs=1e-6)


@pytest.mark.parametrize("solve", [solve_fast, solve_reference])
def test_a_support_that_carries_the_weight_is_a_weightless_object(solve):
    # F_ext = -M g at the centre of mass (no moment): the fingers hold nothing, eta = w mu f_max.
    params = MetricParams(external_force=(0.0, 0.0, 0.5 * 9.81))
    assert solve(grasp(0.0, 0.0, [1, 0, 0]), params).eta == pytest.approx(WIDTH * 0.3 * 30.0, abs=1e-6)


@pytest.mark.parametrize("solve", [solve_fast, solve_reference])
def test_a_push_past_what_friction_holds_is_infeasible(solve):
    # Along the grasp's tangent z the two fingers hold at most 2 mu f_max = 18 N in all: gravity's
    # 4.905 N plus a 14 N push down is 18.905 N, more than they can.
    params = MetricParams(external_force=(0.0, 0.0, -14.0))
    assert solve(grasp(0.0, 0.0, [1, 0, 0]), params).status == SolveStatus.INFEASIBLE
    lighter = MetricParams(external_force=(0.0, 0.0, -13.0))
    assert solve(grasp(0.0, 0.0, [1, 0, 0]), lighter).status.is_feasible
