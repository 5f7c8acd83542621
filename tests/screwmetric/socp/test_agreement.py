"""The fast conic path and the cvxpy reference solve the same SOCP (DESIGN.md section 4)."""

import numpy as np

from screwmetric.socp import MetricParams, solve_fast, solve_reference
from screwmetric.socp.sampling import random_instances


def test_paths_agree_on_random_instances_infeasible_included():
    samples = random_instances(150, seed=7)
    feasible = infeasible = 0
    worst = 0.0
    for s in samples:
        ref = solve_reference(s.instance)
        fast = solve_fast(s.instance)
        assert ref.status.is_feasible == fast.status.is_feasible, (s.family, ref.status, fast.status)
        assert ref.status.is_infeasible == fast.status.is_infeasible
        if ref.eta is not None and fast.eta is not None:
            worst = max(worst, abs(ref.eta - fast.eta))
            feasible += 1
        else:
            infeasible += 1
    assert worst <= 1e-6
    assert feasible >= 60
    assert infeasible >= 20  # about a third of the non-pivot pairs


def test_paths_agree_with_random_parameters(rng):
    samples = random_instances(40, seed=11)
    for s in samples:
        params = MetricParams(
            mu=float(rng.uniform(0.15, 0.8)),
            mu_env=float(rng.uniform(0.2, 0.8)),
            e_r=float(rng.uniform(0.002, 0.03)),
            f_max=float(rng.uniform(5.0, 60.0)),
            mass=float(rng.uniform(0.0, 2.0)),
            com=tuple(rng.uniform(-0.02, 0.02, 3)),
            external_force=tuple(rng.uniform(-3.0, 3.0, 3)),
            external_torque=tuple(rng.uniform(-0.1, 0.1, 3)),
        )
        ref = solve_reference(s.instance, params)
        fast = solve_fast(s.instance, params)
        assert ref.status.is_feasible == fast.status.is_feasible
        if ref.eta is not None and fast.eta is not None:
            assert abs(ref.eta - fast.eta) <= 1e-6


def test_both_paths_return_forces_in_equilibrium():
    params = MetricParams()
    for s in random_instances(30, seed=3):
        for result in (solve_fast(s.instance, params), solve_reference(s.instance, params)):
            if not result.status.is_feasible:
                continue
            forces = result.forces
            assert forces is not None
            inst = s.instance
            weight = params.weight
            total = forces.finger_forces.sum(0) + forces.env_forces.sum(0) + weight
            np.testing.assert_allclose(total, 0.0, atol=1e-6)
            moment = np.cross(inst.contacts, forces.finger_forces).sum(0)
            moment += (forces.finger_torsions[:, None] * inst.normals).sum(0)
            moment += np.cross(inst.env_points, forces.env_forces).sum(0) if inst.n_env else 0.0
            moment += np.cross(params.com, weight)
            np.testing.assert_allclose(moment, result.eta * inst.direction, atol=1e-6)
            # Soft-finger cones and force limits.
            normal = np.sum(forces.finger_forces * inst.normals, axis=1)
            np.testing.assert_allclose(normal, forces.finger_normal_forces, atol=1e-6)
            tangential = np.linalg.norm(forces.finger_forces - normal[:, None] * inst.normals, axis=1)
            cone = np.hypot(tangential, forces.finger_torsions / params.e_r)
            assert np.all(cone <= params.mu * normal + 1e-6)
            assert np.all(normal <= params.f_max + 1e-6) and np.all(normal >= -1e-6)
            # Environment point contacts push, within their cones (the fast path's g_k >= 0 is the cone's).
            if inst.n_env:
                pushed = np.sum(forces.env_forces * inst.env_normals, axis=1)
                slid = np.linalg.norm(forces.env_forces - pushed[:, None] * inst.env_normals, axis=1)
                assert np.all(pushed >= -1e-6) and np.all(slid <= params.mu_env * pushed + 1e-6)
