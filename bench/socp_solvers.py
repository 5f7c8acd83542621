"""The fast path's Clarabel against ECOS and QOCO on the same conic programs: time a solve, and agreement.

    .venv/bin/pip install ecos qoco   # two other interior-point conic solvers, not dependencies
    .venv/bin/python bench/socp_solvers.py [--n 64] [--repeats 5] [--solvers ecos,qoco] [--json]
    .venv/bin/python bench/socp_solvers.py --clarabel-settings [--json]   # Clarabel's own settings

Takes the first ``--n`` instances without environment contacts and with two (the pivot's edge
ends) from ``random_instances(400, seed=0)``, builds each program once with the fast path's layout
(:mod:`screwmetric.socp.layout`) and solves it with ``solve_batch`` (Clarabel, as the planner
calls it) and with each other solver on the same ``A`` and ``b`` (the zero cone's rows as their
equalities, the rest as their cone rows, tolerances 1e-8 like Clarabel's): ``ecos.solve`` with
its data conversion outside the timing (timed at its most favourable), and QOCO (Chari and
Acikmese 2025, a solver for small SOCPs) set up once and re-loaded with ``update_matrix_data``
for each instance, as the fast path re-uses its Clarabel solver. Prints each solver's mean time
per instance over ``--repeats`` passes, the largest difference of eta and whether the solvers
solved the same instances (the first pass); for QOCO also its own solve time (``solve_time_sec``)
and iterations, how many it solved in each pass over the same programs, and what it answers
where Clarabel finds the program infeasible (QOCO has no infeasibility test).

``--clarabel-settings`` times Clarabel alone, ``update`` and ``solve`` per instance, under the
fast path's settings and under each of :data:`CLARABEL_VARIANTS` (its tolerances, equilibration,
the KKT refinement, the LDL library), with its iterations and eta's largest change.
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from typing import Any, NamedTuple

import numpy as np
import scipy.sparse as sp

from screwmetric.socp.fast import DEFAULT_PARAMS, _rhs, make_solver_settings, solve_batch
from screwmetric.socp.layout import conic_layout, make_environment
from screwmetric.socp.problem import tangent_basis
from screwmetric.socp.result import CLARABEL_STATUS, SolveStatus
from screwmetric.socp.sampling import random_instances

#: ECOS exit flags of a solution: optimal, and optimal to reduced accuracy.
ECOS_SOLVED = (0, 10)
#: QOCO's status of a solution that met its tolerances.
QOCO_SOLVED = "QOCO_SOLVED"
SOLVERS = ("ecos", "qoco")


class Programs(NamedTuple):
    """``count`` instances with ``n_env`` environment contacts, as the fast path lays them out."""

    n_env: int
    contacts: np.ndarray
    normals: np.ndarray
    directions: np.ndarray
    env_args: tuple[Any, Any]
    equalities: list[Any]  # the zero cone's rows of A, CSC, one per instance
    cones: list[Any]  # the other rows, CSC
    b: np.ndarray
    q: np.ndarray


def programs(n_env: int, count: int) -> Programs:
    """The first ``count`` instances of ``random_instances(400, seed=0)`` with ``n_env`` contacts."""
    p = DEFAULT_PARAMS
    sample = [s.instance for s in random_instances(400, seed=0) if s.instance.env_points.shape[0] == n_env][:count]
    first = sample[0]
    env = make_environment(first.env_points if n_env else None, first.env_normals if n_env else None)
    contacts = np.stack([s.contacts for s in sample])
    normals = np.stack([s.normals for s in sample])
    directions = np.stack([s.direction for s in sample])
    layout = conic_layout(n_env)
    values = layout.values(
        contacts, normals, tangent_basis(normals), directions, env, np.full(len(sample), p.mu), p.mu_env, p.e_r
    )
    rows = [layout.matrix(v).tocsr() for v in values]
    return Programs(
        n_env,
        contacts,
        normals,
        directions,
        (env.points, env.normals) if n_env else (None, None),
        [m[:6].tocsc() for m in rows],
        [m[6:].tocsc() for m in rows],
        _rhs(n_env, p),
        layout.q,
    )


def _ecos(progs: Programs, repeats: int) -> tuple[float, np.ndarray, dict[str, Any]]:
    """ECOS's time a solve (µs, its data conversion outside the timing) and etas (NaN unsolved)."""
    import ecos  # type: ignore[import-not-found]

    dims = {"l": conic_layout(progs.n_env).n_nonneg, "q": [4, 4] + [3] * progs.n_env, "e": 0}
    tol = {"feastol": 1e-8, "abstol": 1e-8, "reltol": 1e-8}
    eta = np.full(len(progs.cones), np.nan)
    start = time.perf_counter()
    for _ in range(repeats):
        for i, (g, a) in enumerate(zip(progs.cones, progs.equalities, strict=True)):
            sol = ecos.solve(progs.q, g, progs.b[6:], dims, a, progs.b[:6], verbose=False, **tol)
            eta[i] = sol["x"][0] if sol["info"]["exitFlag"] in ECOS_SOLVED else np.nan
    return (time.perf_counter() - start) / repeats / len(eta) * 1e6, eta, {}


def _qoco(progs: Programs, repeats: int) -> tuple[float, np.ndarray, dict[str, Any]]:
    """QOCO's time a solve (µs: data update and solve, as a caller re-uses one solver), etas, and its own figures.

    QOCO is set up once on the first instance and re-loaded with ``update_matrix_data`` for each
    (the pattern is the same), as the fast path re-uses one Clarabel solver. The etas and statuses
    are the first pass's; ``solved_per_pass`` counts each pass's solved instances (the same
    programs every pass).
    """
    import qoco  # type: ignore[import-not-found]

    n_env, b = progs.n_env, progs.b
    solver = qoco.QOCO()
    solver.setup(
        progs.q.shape[0], b.shape[0] - 6, 6, None, progs.q.copy(), progs.equalities[0], b[:6].copy(),
        progs.cones[0], b[6:].copy(), conic_layout(n_env).n_nonneg, 2 + n_env,
        np.array([4, 4] + [3] * n_env, dtype=np.int32),
        verbose=False, abstol=1e-8, reltol=1e-8,
    )  # fmt: skip
    count = len(progs.cones)
    eta = np.full(count, np.nan)
    statuses: list[list[str]] = []
    iterations, own = [], []
    start = time.perf_counter()
    for _ in range(repeats):
        passed = []
        for i, (g, a) in enumerate(zip(progs.cones, progs.equalities, strict=True)):
            solver.update_matrix_data(A=a.data, G=g.data)
            sol = solver.solve()
            passed.append(sol.status)
            if sol.status == QOCO_SOLVED:
                iterations.append(sol.iters)
                own.append(sol.solve_time_sec)
            if not statuses:
                eta[i] = sol.x[0] if sol.status == QOCO_SOLVED else np.nan
        statuses.append(passed)
    us = (time.perf_counter() - start) / repeats / count * 1e6
    return (
        us,
        eta,
        {
            "own_solve_us": float(np.median(own) * 1e6) if own else None,
            "iterations": float(np.median(iterations)) if iterations else None,
            "solved_per_pass": [sum(st == QOCO_SOLVED for st in passed) for passed in statuses],
            "statuses": statuses[0],
        },
    )


#: Clarabel settings tried against the fast path's (``make_solver_settings`` changes), by name.
CLARABEL_VARIANTS: dict[str, dict[str, Any]] = {
    "fast path's": {},
    "tolerances 1e-7": {"tol_gap_abs": 1e-7, "tol_gap_rel": 1e-7, "tol_feas": 1e-7},
    "no equilibration": {"equilibrate_enable": False},
    "iterative refinement": {"iterative_refinement_enable": True},
    "faer LDL": {"direct_solve_method": "faer"},
}


def clarabel_variants(n_env: int, count: int, repeats: int) -> list[dict[str, Any]]:
    """Clarabel's ``update`` and ``solve`` per instance (µs, iterations) under each of :data:`CLARABEL_VARIANTS`.

    One solver per variant, set up on the first instance and re-loaded with each instance's A, as
    the fast path does; eta's largest difference from the fast path's settings where both solved.
    """
    import clarabel

    progs = programs(n_env, count)
    layout = conic_layout(n_env)
    full = [sp.vstack([a, g]).tocsc() for a, g in zip(progs.equalities, progs.cones, strict=True)]
    values = [m.data.tolist() for m in full]
    rows, reference = [], None
    for name, changes in CLARABEL_VARIANTS.items():
        settings = make_solver_settings(**changes)
        solver = clarabel.DefaultSolver(layout.P, layout.q, full[0], progs.b, layout.cones, settings)
        eta, iterations = np.full(count, np.nan), list[int]()
        start = time.perf_counter()
        for _ in range(repeats):
            iterations = []
            for i, v in enumerate(values):
                solver.update(A=v)
                sol = solver.solve()
                iterations.append(sol.iterations)
                eta[i] = sol.x[0] if CLARABEL_STATUS.get(str(sol.status)) is SolveStatus.OPTIMAL else np.nan
        us = (time.perf_counter() - start) / repeats / count * 1e6
        reference = eta.copy() if reference is None else reference
        both = np.isfinite(reference) & np.isfinite(eta)
        rows.append({
            "settings": name, "us": us, "iterations": float(np.median(iterations)),
            "max_abs_diff": float(np.max(np.abs(eta[both] - reference[both]))) if both.any() else None,
            "solved_same": bool(np.all(np.isfinite(reference) == np.isfinite(eta))),
        })  # fmt: skip
    return rows


def compare(n_env: int, count: int, repeats: int, solvers: tuple[str, ...] = SOLVERS) -> dict[str, Any]:
    """Clarabel's time a solve (µs) against each of ``solvers`` on ``count`` instances with ``n_env`` contacts.

    For each other solver: its time, the largest difference of eta where both solved, whether
    they solved the same instances, and what it answered on the instances Clarabel finds infeasible.
    """
    progs = programs(n_env, count)
    start = time.perf_counter()
    for _ in range(repeats):
        reference = solve_batch(progs.contacts, progs.normals, progs.directions, *progs.env_args, DEFAULT_PARAMS)
    row: dict[str, Any] = {
        "env_contacts": n_env,
        "instances": len(progs.cones),
        "clarabel_infeasible": int(np.count_nonzero(~np.isfinite(reference.eta))),
        "clarabel_us": (time.perf_counter() - start) / repeats / len(progs.cones) * 1e6,
    }
    infeasible = ~np.isfinite(reference.eta)
    for name in solvers:
        try:
            us, eta, extra = {"ecos": _ecos, "qoco": _qoco}[name](progs, repeats)
        except ImportError:
            row[name] = None  # not installed
            continue
        both = np.isfinite(reference.eta) & np.isfinite(eta)
        statuses = extra.pop("statuses", None)
        if statuses is not None:
            pairs = zip(statuses, infeasible, strict=True)
            extra["on_clarabel_infeasible"] = dict(Counter(s for s, bad in pairs if bad))
        row[name] = {
            "us": us,
            "max_abs_diff": float(np.max(np.abs(reference.eta[both] - eta[both]))) if both.any() else None,
            "solved_agree": bool(np.all(np.isfinite(reference.eta) == np.isfinite(eta))),
            **extra,
        }
    return row


def main() -> None:
    """Compare the solvers with and without environment contacts and print the numbers."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=64)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--solvers", default=",".join(SOLVERS), help="comma-separated, of: " + ", ".join(SOLVERS))
    parser.add_argument("--clarabel-settings", action="store_true", help="time Clarabel's settings instead")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    if args.clarabel_settings:
        variants = {k: clarabel_variants(k, args.n, args.repeats) for k in (0, 2)}
        if args.json:
            print(json.dumps(variants, indent=1))
            return
        for k, found in variants.items():
            for v in found:
                diff = "n/a" if v["max_abs_diff"] is None else f"{v['max_abs_diff']:.1e}"
                same = "the same" if v["solved_same"] else "DIFFERENT"
                print(
                    f"K={k} {v['settings']}: {v['us']:.0f} us a solve, {v['iterations']:.0f} iterations (median), "
                    f"eta within {diff} N m of the fast path's, solved {same}"
                )
        return
    solvers = tuple(s for s in args.solvers.split(",") if s)
    unknown = set(solvers) - set(SOLVERS)
    if unknown:
        parser.error(f"unknown solvers: {', '.join(sorted(unknown))}")
    rows = [compare(k, args.n, args.repeats, solvers) for k in (0, 2)]
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    for r in rows:
        line = f"K={r['env_contacts']} ({r['instances']} instances, {r['clarabel_infeasible']} infeasible): "
        line += f"Clarabel {r['clarabel_us']:.0f} us a solve"
        for name in solvers:
            o = r[name]
            if o is None:
                line += f"; {name} not installed (.venv/bin/pip install {name})"
                continue
            diff = "n/a" if o["max_abs_diff"] is None else f"{o['max_abs_diff']:.1e}"
            same = "the same" if o["solved_agree"] else "DIFFERENT"
            line += f"; {name} {o['us']:.0f} us, eta within {diff} N m, solved {same}"
            if "own_solve_us" in o:
                line += f" (solved: own solve {o['own_solve_us'] or float('nan'):.0f} us and "
                line += f"{o['iterations'] or float('nan'):.0f} iterations, medians"
                line += f"; solved per pass {o['solved_per_pass']}"
                line += f"; on Clarabel's infeasible: {o['on_clarabel_infeasible']})"
        print(line)


if __name__ == "__main__":
    main()
