"""FGE worker throughput: the same synthetic trials evaluated serially and on LocalClusters of 1..N workers."""

from __future__ import annotations

import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from screwgrasp_client.trials import write_trial

from screwgrasp.benchmarks.trials import synthetic_trial
from service.worker.batch import run_batch
from service.worker.tasks import evaluate_trial


@dataclass(frozen=True)
class WorkerRun:
    """One batch run.

    Attributes:
        workers: LocalCluster worker processes (single-threaded).
        trials_per_min: Trials per minute once the cluster was up.
        startup_s: Cluster start-up, seconds.
        wall_s: Whole run, seconds.
    """

    workers: int
    trials_per_min: float
    startup_s: float
    wall_s: float


@dataclass(frozen=True)
class FgeBenchmark:
    """Throughput of the FGE worker.

    Attributes:
        trials: Trials per run (half random screws, half pivots).
        points: Points per cloud.
        serial_trials_per_min: One process, no Dask (the cost of the work itself).
        serial_median_s: Median seconds per trial in that process.
        runs: One entry per worker count.
        speedup: ``trials_per_min`` of the largest worker count over that of 1 worker.
    """

    trials: int
    points: int
    serial_trials_per_min: float
    serial_median_s: float
    runs: list[WorkerRun] = field(default_factory=list)
    speedup: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form."""
        return asdict(self)


def run_fge_benchmark(
    trials: int = 100, points: int = 3000, workers: tuple[int, ...] = (1, 2), seed: int = 0
) -> FgeBenchmark:
    """Write ``trials`` synthetic trials and evaluate them serially, then on each worker count.

    Args:
        trials: Trials per run.
        points: Points per cloud (a simulated eye-in-hand cloud after voxel filtering).
        workers: Worker counts to run.
        seed: Seed of the trial set.
    """
    with tempfile.TemporaryDirectory(prefix="screwgrasp-bench-fge-") as tmp:
        trials_dir = Path(tmp) / "trials"
        docs = []
        for i in range(trials):
            trial = synthetic_trial(i, seed=seed, points=points, task="pivot" if i % 2 else "random")
            path = write_trial(trials_dir / f"{trial.trial_id}.json", trial.model_dump(mode="json", exclude_none=True))
            docs.append(path.read_bytes())
        evaluate_trial(docs[0])  # load the network once before timing
        times = []
        for doc in docs:
            start = time.perf_counter()
            evaluate_trial(doc)
            times.append(time.perf_counter() - start)
        times_sorted = sorted(times)
        runs = []
        for n in workers:
            summary = run_batch(trials_dir, Path(tmp) / f"out-{n}", workers=n, progress=False)
            runs.append(WorkerRun(n, summary.trials_per_min, summary.startup_s, summary.wall_s))
    by_workers = {r.workers: r.trials_per_min for r in runs}
    top = max(by_workers)
    return FgeBenchmark(
        trials=trials,
        points=points,
        serial_trials_per_min=60.0 * trials / sum(times),
        serial_median_s=times_sorted[len(times_sorted) // 2],
        runs=runs,
        speedup=by_workers[top] / by_workers[1] if 1 in by_workers and top != 1 else None,
    )
