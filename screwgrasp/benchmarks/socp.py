"""``screwgrasp bench socp``: the fast conic path against the cvxpy reference, in one run."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from screwmetric.socp.fast import solve_batch, solve_fast
from screwmetric.socp.reference import solve_reference
from screwmetric.socp.sampling import random_instances


@dataclass(frozen=True)
class SocpBenchmark:
    """Measured numbers of one benchmark run.

    Attributes:
        n: Number of random instances (families pivot / horizontal / random in turn).
        seed: Seed of the instances.
        fast_median_ms: Median wall time of one ``solve_fast`` call, ms.
        reference_median_ms: Median wall time of one ``solve_reference`` call (cvxpy builds and
            solves), ms.
        speedup: ``reference_median_ms / fast_median_ms``.
        max_abs_diff: Largest ``|eta_fast - eta_reference|`` over instances both call feasible, N m.
        status_mismatches: Instances whose two statuses differ in feasibility.
        infeasible: Instances the reference found infeasible.
        batch_ms_per_solve: ``solve_batch`` wall time per pair for a grid of ``n`` contact pairs
            on one box with one pivot screw (how the planner and the data generator call it), ms.
    """

    n: int
    seed: int
    fast_median_ms: float
    reference_median_ms: float
    speedup: float
    max_abs_diff: float
    status_mismatches: int
    infeasible: int
    batch_ms_per_solve: float

    def to_dict(self) -> dict[str, float | int]:
        """Plain-JSON form."""
        return asdict(self)


def _batch_ms_per_solve(n: int, repeats: int = 5) -> float:
    """Median over ``repeats`` of the per-pair time of one batch call on a face grid."""
    ext = np.array([0.16, 0.06, 0.22])
    half = 0.5 * ext
    xs, zs = np.meshgrid(np.linspace(-half[0], half[0], 20), np.linspace(-half[2], half[2], max(1, n // 20)))
    x, z = xs.ravel()[:n], zs.ravel()[:n]
    contacts = np.stack(
        [np.stack([x, np.full_like(x, -half[1]), z], 1), np.stack([x, np.full_like(x, half[1]), z], 1)], 1
    )
    normals = np.broadcast_to(np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]]), contacts.shape)
    env = np.array([[half[0], -half[1], -half[2]], [half[0], half[1], -half[2]]])
    env_n = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        solve_batch(contacts, normals, [0.0, 1.0, 0.0], env, env_n)
        times.append((time.perf_counter() - start) / contacts.shape[0])
    return float(np.median(times) * 1e3)


def run_socp_benchmark(n: int = 200, seed: int = 0, progress: Callable[[int], None] | None = None) -> SocpBenchmark:
    """Time both paths on the same ``n`` random instances and compare their answers.

    Args:
        n: Number of instances.
        seed: Seed of the instances.
        progress: Called with 1 after each instance (for a progress bar).

    Returns:
        The measured numbers.
    """
    samples = random_instances(n, seed)
    for s in samples[: min(10, n)]:  # warm up caches, solvers and cvxpy's imports
        solve_fast(s.instance)
        solve_reference(s.instance)
    fast_t, ref_t, diffs = [], [], []
    fast_results, ref_results = [], []
    for s in samples:  # one pass per path, so neither evicts the other's caches mid-measurement
        start = time.perf_counter()
        fast_results.append(solve_fast(s.instance))
        fast_t.append(time.perf_counter() - start)
    for s in samples:
        start = time.perf_counter()
        ref_results.append(solve_reference(s.instance))
        ref_t.append(time.perf_counter() - start)
        if progress is not None:
            progress(1)
    mismatches = infeasible = 0
    for fast, ref in zip(fast_results, ref_results, strict=True):
        infeasible += int(ref.status.is_infeasible)
        if fast.status.is_feasible != ref.status.is_feasible:
            mismatches += 1
        elif fast.eta is not None and ref.eta is not None:
            diffs.append(abs(fast.eta - ref.eta))
    fast_ms = float(np.median(fast_t) * 1e3)
    ref_ms = float(np.median(ref_t) * 1e3)
    return SocpBenchmark(
        n=n,
        seed=seed,
        fast_median_ms=fast_ms,
        reference_median_ms=ref_ms,
        speedup=ref_ms / fast_ms,
        max_abs_diff=float(max(diffs, default=0.0)),
        status_mismatches=mismatches,
        infeasible=infeasible,
        batch_ms_per_solve=_batch_ms_per_solve(max(n, 20)),
    )
