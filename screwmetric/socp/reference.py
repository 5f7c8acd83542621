"""The readable reference of the grasp metric: the SOCP of DESIGN.md section 4 written in cvxpy.

This is the definition the fast path (:mod:`screwmetric.socp.fast`) is tested against. It builds
the problem afresh for every instance, which costs a few milliseconds of cvxpy canonicalisation
per solve: use it to check, not to label datasets.

    maximise  eta
    finger i: F_i = a_i t1_i + b_i t2_i + f_i n_i,  M_i = c_i x F_i + tau_i n_i
              ||(a_i, b_i, tau_i / e_r)|| <= mu f_i,  0 <= f_i <= f_max
    env k:    G_k = a_k s1_k + b_k s2_k + g_k v_k,   M_k = e_k x G_k
              ||(a_k, b_k)|| <= mu_env g_k,          g_k >= 0
    sum F + sum G + M g = 0
    sum M + com x (M g) = eta l
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np

from screwmetric.socp.problem import GraspInstance, MetricParams, tangent_basis
from screwmetric.socp.result import CVXPY_STATUS, ContactForces, MetricResult, SolveStatus


def _cross_matrix(v: np.ndarray) -> np.ndarray:
    """``[v]x``, shape (3, 3), with ``[v]x w = v x w``."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def solve_reference(instance: GraspInstance, params: MetricParams | None = None) -> MetricResult:
    """Solve the grasp metric SOCP with cvxpy (solver: Clarabel).

    Args:
        instance: Contacts, inward normals, task direction and environment contacts in {O}.
        params: Physical parameters; the design's defaults when ``None``.

    Returns:
        eta (N m), status and the contact wrenches at the optimum.
    """
    p = params or MetricParams()
    t1, t2 = tangent_basis(instance.normals)
    a = cp.Variable(2)
    b = cp.Variable(2)
    f = cp.Variable(2)
    tau = cp.Variable(2)
    eta = cp.Variable()

    constraints: list[cp.Constraint] = [f >= 0, f <= p.f_max]
    forces = []
    moments = []
    for i in range(2):
        force = a[i] * t1[i] + b[i] * t2[i] + f[i] * instance.normals[i]
        forces.append(force)
        moments.append(_cross_matrix(instance.contacts[i]) @ force + tau[i] * instance.normals[i])
        constraints.append(cp.SOC(p.mu * f[i], cp.hstack([a[i], b[i], tau[i] / p.e_r])))

    k_env = instance.n_env
    env_forces = []
    if k_env:
        s1, s2 = tangent_basis(instance.env_normals)
        ea = cp.Variable(k_env)
        eb = cp.Variable(k_env)
        eg = cp.Variable(k_env)
        constraints.append(eg >= 0)
        for k in range(k_env):
            force = ea[k] * s1[k] + eb[k] * s2[k] + eg[k] * instance.env_normals[k]
            env_forces.append(force)
            forces.append(force)
            moments.append(_cross_matrix(instance.env_points[k]) @ force)
            constraints.append(cp.SOC(p.mu_env * eg[k], cp.hstack([ea[k], eb[k]])))

    weight = p.weight
    constraints.append(sum(forces) + weight + np.asarray(p.external_force) == 0)
    constraints.append(
        sum(moments) + np.cross(p.com, weight) + np.asarray(p.external_torque) == eta * instance.direction
    )

    problem = cp.Problem(cp.Maximize(eta), constraints)
    try:
        problem.solve(solver=cp.CLARABEL)
    except cp.error.SolverError:
        return MetricResult(None, SolveStatus.NUMERICAL_ERROR, None)
    status = CVXPY_STATUS.get(str(problem.status), SolveStatus.NUMERICAL_ERROR)
    if not status.is_feasible:
        return MetricResult(None, status, None)

    finger_forces = np.stack([np.asarray(F.value, dtype=np.float64) for F in forces[:2]])
    env = np.stack([np.asarray(G.value, dtype=np.float64) for G in env_forces]) if k_env else np.zeros((0, 3))
    return MetricResult(
        float(eta.value),
        status,
        ContactForces(finger_forces, np.asarray(tau.value, float), np.asarray(f.value, float), env),
    )
