"""The fast path's Clarabel against ECOS on the same conic programs: time a solve, and agreement.

    .venv/bin/pip install ecos   # another interior-point conic solver, not a dependency
    .venv/bin/python bench/socp_solvers.py [--n 64] [--repeats 5] [--json]

Takes the first ``--n`` instances without environment contacts and with two (the pivot's edge
ends) from ``random_instances(400, seed=0)``, builds each program once with the fast path's layout
(:mod:`screwmetric.socp.layout`) and solves it with ``solve_batch`` (Clarabel, as the planner
calls it) and with ``ecos.solve`` on the same ``A`` and ``b`` (the zero cone's rows as ECOS's
equalities, the rest as its cone rows, tolerances 1e-8 like Clarabel's). Prints each solver's
mean time per instance over ``--repeats`` passes (data conversion outside ECOS's timing, so it is
timed at its most favourable), the largest difference of eta and whether the two agree on which
instances are feasible.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np

from screwmetric.socp.fast import DEFAULT_PARAMS, _rhs, solve_batch
from screwmetric.socp.layout import conic_layout, make_environment
from screwmetric.socp.problem import tangent_basis
from screwmetric.socp.sampling import random_instances

#: ECOS exit flags of a solution: optimal, and optimal to reduced accuracy.
ECOS_SOLVED = (0, 10)


def compare(n_env: int, count: int, repeats: int) -> dict[str, Any]:
    """Clarabel's and ECOS's time a solve (µs) and their agreement on ``count`` instances with ``n_env`` contacts."""
    import ecos  # type: ignore[import-not-found]

    p = DEFAULT_PARAMS
    sample = [s.instance for s in random_instances(400, seed=0) if s.instance.env_points.shape[0] == n_env][:count]
    first = sample[0]
    env = make_environment(first.env_points if n_env else None, first.env_normals if n_env else None)
    contacts = np.stack([s.contacts for s in sample])
    normals = np.stack([s.normals for s in sample])
    directions = np.stack([s.direction for s in sample])
    env_args = (env.points, env.normals) if n_env else (None, None)

    start = time.perf_counter()
    for _ in range(repeats):
        clarabel_result = solve_batch(contacts, normals, directions, *env_args, p)
    clarabel_us = (time.perf_counter() - start) / repeats / len(sample) * 1e6

    layout = conic_layout(n_env)
    values = layout.values(
        contacts, normals, tangent_basis(normals), directions, env, np.full(len(sample), p.mu), p.mu_env, p.e_r
    )
    b = _rhs(n_env, p)
    rows = [layout.matrix(v).tocsr() for v in values]
    equalities = [m[:6].tocsc() for m in rows]
    cones = [m[6:].tocsc() for m in rows]
    dims = {"l": 4 + n_env, "q": [4, 4] + [3] * n_env, "e": 0}
    tol = {"feastol": 1e-8, "abstol": 1e-8, "reltol": 1e-8}
    eta = np.full(len(sample), np.nan)
    start = time.perf_counter()
    for _ in range(repeats):
        for i in range(len(sample)):
            sol = ecos.solve(layout.q, cones[i], b[6:], dims, equalities[i], b[:6], verbose=False, **tol)
            eta[i] = sol["x"][0] if sol["info"]["exitFlag"] in ECOS_SOLVED else np.nan
    ecos_us = (time.perf_counter() - start) / repeats / len(sample) * 1e6

    both = np.isfinite(clarabel_result.eta) & np.isfinite(eta)
    return {
        "env_contacts": n_env,
        "instances": len(sample),
        "clarabel_us": clarabel_us,
        "ecos_us": ecos_us,
        "max_abs_diff": float(np.max(np.abs(clarabel_result.eta[both] - eta[both]))) if both.any() else None,
        "feasible_agree": bool(np.all(np.isfinite(clarabel_result.eta) == np.isfinite(eta))),
    }


def main() -> None:
    """Compare the two solvers with and without environment contacts and print the numbers."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--n", type=int, default=64)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = [compare(k, args.n, args.repeats) for k in (0, 2)]
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    for r in rows:
        print(
            f"K={r['env_contacts']} ({r['instances']} instances): Clarabel {r['clarabel_us']:.0f} us, "
            f"ECOS {r['ecos_us']:.0f} us a solve; eta within {r['max_abs_diff']:.1e} N m, "
            f"feasibility {'the same' if r['feasible_agree'] else 'DIFFERENT'}"
        )


if __name__ == "__main__":
    main()
