"""The fast path of the grasp metric: the same SOCP built directly as a Clarabel conic program.

The program (variables, rows and cones, built once per number of environment contacts) is
:mod:`screwmetric.socp.layout`; each instance only fills the ``nnz`` values of ``A`` and ``b``,
vectorised over a batch. Each thread sets up one Clarabel solver per K and re-uses it through
``update(A=..., b=...)``, which keeps the symbolic factorisation of the KKT system: a batch of N
pairs costs one set-up and N solves.
"""

from __future__ import annotations

import threading
from functools import lru_cache
from typing import Any

import clarabel
import numpy as np
from numpy.typing import ArrayLike, NDArray

from screwmetric.errors import InvalidInputError, SolverError
from screwmetric.socp.layout import ConicLayout, conic_layout, make_environment
from screwmetric.socp.problem import GraspInstance, MetricParams, tangent_basis
from screwmetric.socp.result import CLARABEL_STATUS, BatchMetricResult, MetricResult, SolveStatus

Array = NDArray[np.float64]

#: The design's default parameters, built once.
DEFAULT_PARAMS = MetricParams()


@lru_cache(maxsize=1)
def solver_settings() -> clarabel.DefaultSettings:
    """The fast path's Clarabel settings, :func:`make_solver_settings` with no changes (cached: do not mutate)."""
    return make_solver_settings()


def make_solver_settings(**changes: Any) -> clarabel.DefaultSettings:
    """Clarabel settings of the fast path: silent, default tolerances (1e-8), no presolve.

    Presolve and chordal decomposition are off so that ``update`` may change A and b in place.
    Iterative refinement of the KKT solves is off: on these 15- to 30-variable programs the
    direct LDL solve is already accurate to the tolerances (over 600 sampled instances of the
    three screw families the statuses are the same and eta moves by at most 1.1e-9 N m, well
    inside the 1e-8 tolerance), and the refinement steps cost a quarter of each solve
    (docs/socp.md).

    Args:
        changes: Settings to set after these, by Clarabel's names (``bench/socp_solvers.py``
            times variants this way).
    """
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.presolve_enable = False
    settings.chordal_decomposition_enable = False
    settings.input_sparse_dropzeros = False
    settings.max_threads = 1
    settings.iterative_refinement_enable = False
    for name, value in changes.items():
        setattr(settings, name, value)
    return settings


_THREAD_STATE = threading.local()


def _solver_for(layout: ConicLayout, values: Array, b: Array) -> clarabel.DefaultSolver:
    """This thread's Clarabel solver for ``layout``, loaded with the data ``values`` and ``b``.

    Setting a solver up (KKT pattern, symbolic factorisation) costs about as much as a solve, so
    each thread keeps one per K and only updates A and b afterwards. Solvers are not shared
    between threads.
    """
    solvers: dict[int, clarabel.DefaultSolver] = _THREAD_STATE.__dict__.setdefault("solvers", {})
    solver = solvers.get(layout.n_env)
    if solver is None:
        solver = clarabel.DefaultSolver(layout.P, layout.q, layout.matrix(values), b, layout.cones, solver_settings())
        solvers[layout.n_env] = solver
    else:
        solver.update(A=values, b=b)
    return solver


@lru_cache(maxsize=64)
def _rhs(n_env: int, params: MetricParams) -> Array:
    """Cached ``conic_layout(n_env).rhs(params)`` (read-only)."""
    b = conic_layout(n_env).rhs(params)
    b.setflags(write=False)
    return b


def _as_batch(values: ArrayLike, shape_tail: tuple[int, ...], name: str) -> Array:
    arr = np.asarray(values, dtype=np.float64)
    if arr.shape[1:] != shape_tail or arr.ndim != len(shape_tail) + 1:
        raise InvalidInputError(
            f"{name} must have shape (N, {', '.join(map(str, shape_tail))}), got {arr.shape}", field=name
        )
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name} must be finite", field=name)
    return arr


def solve_batch(
    contacts: ArrayLike,
    normals: ArrayLike,
    direction: ArrayLike,
    env_points: ArrayLike | None = None,
    env_normals: ArrayLike | None = None,
    params: MetricParams | None = None,
    *,
    mu: ArrayLike | None = None,
) -> BatchMetricResult:
    """Solve the grasp metric for N contact pairs that share one environment.

    Args:
        contacts: Finger contacts in {O}, shape (N, 2, 3), metres.
        normals: Inward unit normals, shape (N, 2, 3) (not re-normalised: pass unit vectors).
        direction: Unit task direction, shape (3,) for all or (N, 3) per instance.
        env_points: Environment contacts shared by all instances, shape (K, 3), or ``None``.
        env_normals: Their inward unit normals, shape (K, 3), or ``None``.
        params: Physical parameters (defaults when ``None``).
        mu: Optional finger friction per instance, shape (N,), overriding ``params.mu`` (for
            friction draws when labelling data).

    Returns:
        eta, statuses and contact wrenches for every instance.

    Raises:
        InvalidInputError: shapes do not match.
        SolverError: Clarabel rejected the problem data.
    """
    p = params or DEFAULT_PARAMS
    c = _as_batch(contacts, (2, 3), "contacts")
    nrm = _as_batch(normals, (2, 3), "normals")
    count = c.shape[0]
    if nrm.shape[0] != count:
        raise InvalidInputError("contacts and normals must have the same N", field="normals")
    d = np.asarray(direction, dtype=np.float64)
    d = np.broadcast_to(d, (count, 3)) if d.shape == (3,) else _as_batch(d, (3,), "direction")
    env = make_environment(env_points, env_normals)
    mu_arr = np.full(count, p.mu) if mu is None else np.broadcast_to(np.asarray(mu, dtype=np.float64), (count,))
    if np.any(~np.isfinite(mu_arr) | (mu_arr <= 0)):
        raise InvalidInputError("mu must be finite and > 0", field="mu")

    layout = conic_layout(env.points.shape[0])
    k_env = layout.n_env
    env_forces = np.zeros((count, 0, 3))
    statuses: list[SolveStatus] = []
    if count == 0:
        empty = np.zeros((0, 2))
        return BatchMetricResult(np.zeros(0), (), np.zeros((0, 2, 3)), empty, empty, np.zeros((0, k_env, 3)))

    if count == 1:
        values = layout.values_single(c[0], nrm[0], d[0], env, float(mu_arr[0]), p.mu_env, p.e_r)[None]
    else:
        values = layout.values(c, nrm, tangent_basis(nrm), d, env, mu_arr, p.mu_env, p.e_r)
    b = _rhs(layout.n_env, p)
    solutions = np.full((count, layout.n_cols), np.nan)
    # Clarabel reads a Python list of floats into A's values about three times faster than a numpy
    # row (3 against 10 microseconds, of a solve's ~120 here): the rows go over as lists.
    rows = values.tolist()
    for idx in range(count):
        try:
            if idx == 0:
                solver = _solver_for(layout, values[0], b)
            else:
                solver.update(A=rows[idx])
            solution = solver.solve()
        except (ValueError, RuntimeError, TypeError) as exc:  # clarabel raises these on bad data
            raise SolverError(f"clarabel rejected the conic program: {exc}") from exc
        status = CLARABEL_STATUS.get(str(solution.status), SolveStatus.NUMERICAL_ERROR)
        statuses.append(status)
        if status.is_feasible:
            solutions[idx] = solution.x

    eta = solutions[:, 0].copy()
    fingers = solutions[:, 1:9].reshape(count, 2, 4)
    # Force of a contact = its friction frame (read back from A's force rows) times (a, b, f).
    finger_forces = np.einsum("nijk,nij->nik", values[:, layout.finger_frame_slots], fingers[..., :3])
    normal_forces = fingers[..., 2].copy()
    torsions = fingers[..., 3].copy()
    if k_env:
        g = solutions[:, 9:].reshape(count, k_env, 3)
        env_forces = np.einsum("nijk,nij->nik", values[:, layout.env_frame_slots], g)
    return BatchMetricResult(eta, tuple(statuses), finger_forces, torsions, normal_forces, env_forces)


def solve_fast(instance: GraspInstance, params: MetricParams | None = None) -> MetricResult:
    """Solve the grasp metric of one instance on the fast path.

    Args:
        instance: Contacts, inward normals, task direction and environment contacts in {O}.
        params: Physical parameters; the design's defaults when ``None``.

    Returns:
        eta (N m), status and contact wrenches, as :func:`~screwmetric.socp.reference.solve_reference`.
    """
    batch = solve_batch(
        instance.contacts[None],
        instance.normals[None],
        instance.direction,
        instance.env_points,
        instance.env_normals,
        params,
    )
    return batch.result(0)
