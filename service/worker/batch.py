"""``screwgrasp fge run``: FGE of a directory of trials on Dask, one task per trial, resumable.

Each result row is appended to ``OUT/results.jsonl`` (one JSON object a line, flushed and synced)
as soon as its task finishes, so a run that is stopped loses at most the trials still running. A
rerun reads the rows already there and submits only the trials without one (a torn last line
from a killed run is dropped). ``OUT/manifest.json`` records k, m and the model; a rerun with
other settings is refused rather than mixing two evaluations. Tasks carry ``retries``: a worker
that dies mid-trial has its trial rerun elsewhere (the scheduler reschedules the tasks of a lost
worker; an exception inside a task is retried up to ``retries`` times).
"""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import orjson

from models.jobs import check_manifest, dask_client
from models.names import DEFAULT_MODEL
from screwmetric.errors import InvalidInputError, ScrewGraspError
from service.worker.tasks import evaluate_trial, warm_worker
from service.worker.trial import list_trials, parse_trial

MANIFEST_VERSION = 1
RESULTS = "results.jsonl"


@dataclass(frozen=True)
class BatchSummary:
    """What a run did.

    Attributes:
        trials: Trial files in the directory.
        evaluated: Trials evaluated by this run.
        skipped: Trials that already had a result.
        failed: Trials whose result is an error (bad trial), over the whole output.
        no_fge: Trials whose pairs are all infeasible (no FGE), over the whole output.
        wall_s: Wall time of this run, seconds.
        startup_s: Of which starting the cluster (or connecting to the scheduler) and loading the
            network on every worker, seconds.
        trials_per_min: Trials evaluated per minute once the cluster was up.
        workers: Dask workers used (0 when nothing was left to do).
        fge_median: Median FGE over the output's trials that have one.
        fge_at_1_median: Median FGE@1 over the same trials.
        out: Output directory.
    """

    trials: int
    evaluated: int
    skipped: int
    failed: int
    no_fge: int
    wall_s: float
    startup_s: float
    trials_per_min: float
    workers: int
    fge_median: float | None
    fge_at_1_median: float | None
    out: str

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form."""
        return asdict(self)


def results_path(out: str | Path) -> Path:
    """Path of the result rows in ``out``."""
    return Path(out) / RESULTS


def read_results(out: str | Path) -> list[dict[str, Any]]:
    """The result rows of an output directory (a torn last line is ignored); [] when there is none."""
    path = results_path(out)
    if not path.exists():
        return []
    rows = []
    for line in path.read_bytes().splitlines():
        try:
            rows.append(orjson.loads(line))
        except orjson.JSONDecodeError:
            continue
    return rows


def _repair_tail(path: Path) -> None:
    """Cut a torn last line (no newline) left by a killed run, so appends start on a fresh line."""
    if not path.exists() or path.stat().st_size == 0:
        return
    data = path.read_bytes()
    if not data.endswith(b"\n"):
        with path.open("r+b") as fh:
            fh.truncate(data.rfind(b"\n") + 1)


class _ResultWriter:
    """Appends rows to ``results.jsonl``, each flushed and fsynced before the next."""

    def __init__(self, path: Path) -> None:
        _repair_tail(path)
        self._fh = path.open("ab")

    def write(self, row: dict[str, Any]) -> None:
        self._fh.write(orjson.dumps(row) + b"\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        self._fh.close()


def _error_row(name: str, exc: ScrewGraspError) -> dict[str, Any]:
    return {
        "trial_id": name,
        "object": "unknown",
        "task": "unknown",
        "status": "error",
        "result": None,
        "error": exc.to_dict(),
        "finished_at": time.time(),
    }


def _medians(rows: list[dict[str, Any]]) -> tuple[float | None, float | None]:
    fge = [r["result"]["fge"] for r in rows if r.get("status") == "ok" and r["result"]["fge"] is not None]
    at1 = [r["result"]["fge_at_1"] for r in rows if r.get("status") == "ok" and r["result"]["fge_at_1"] is not None]
    return (statistics.median(fge) if fge else None), (statistics.median(at1) if at1 else None)


def _pending(files: list[Path], done: set[str]) -> Iterator[tuple[str, bytes | ScrewGraspError]]:
    """``(trial_id, document)`` for each trial without a result; a bad file yields its error.

    A file whose ``trial_id`` an earlier file already has is an error too (keyed by its file
    name): results are keyed by trial id, so the second would overwrite or duplicate the first.
    """
    seen: set[str] = set()
    for path in files:
        text = path.read_bytes()
        try:
            trial_id = parse_trial(text, path.name).trial_id
            if trial_id in seen:
                raise InvalidInputError(
                    f"{path.name}: trial_id {trial_id!r} is already used by another file; give each trial its own id",
                    field="trial_id",
                )
        except ScrewGraspError as exc:
            if path.stem not in done:
                yield path.stem, exc
            continue
        seen.add(trial_id)
        if trial_id not in done:
            yield trial_id, text


def run_batch(
    trials_dir: str | Path,
    out: str | Path,
    *,
    k: int | None = None,
    m: int | None = None,
    model: str = DEFAULT_MODEL,
    rerank: int | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    retries: int = 3,
    progress: bool = True,
) -> BatchSummary:
    """Evaluate (or finish evaluating) every trial of a directory.

    Args:
        trials_dir: Directory of trial files (``*.json``, format ``screwgrasp.trial``).
        out: Output directory (created): ``results.jsonl`` and ``manifest.json``.
        k: Network cells (default by each trial's source: 10 simulated, 5 real).
        m: SOCP cells (100 simulated, 50 real).
        model: Shipped network to evaluate.
        rerank: The exact re-rank's cells for every trial (``None``: each trial's own plan option).
        scheduler: Dask scheduler address (``tcp://host:8786``); ``None`` starts a LocalCluster.
        workers: LocalCluster worker processes (default: the machine's cores).
        retries: Times a failing task is retried.
        progress: Show a progress bar (rate and ETA) on stderr.

    Returns:
        The run's summary.

    Raises:
        InvalidInputError: no trials, or ``out`` holds an evaluation with other settings.
    """
    files = list_trials(trials_dir)
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    settings = {"version": MANIFEST_VERSION, "k": k, "m": m, "model": model}
    check_manifest(out_dir, settings if rerank is None else {**settings, "rerank": rerank}, "evaluation")
    done = {str(r["trial_id"]) for r in read_results(out_dir)}
    pending = list(_pending(files, done))
    n_workers = workers or os.cpu_count() or 1
    start = time.perf_counter()
    evaluated = 0
    startup = 0.0
    writer = _ResultWriter(results_path(out_dir))
    try:
        to_run: list[tuple[str, bytes]] = []
        for tid, doc in pending:
            if isinstance(doc, ScrewGraspError):
                writer.write(_error_row(tid, doc))
                evaluated += 1
            else:
                to_run.append((tid, doc))
        if to_run:
            from dask.distributed import as_completed
            from tqdm import tqdm

            client, cluster = dask_client(scheduler, n_workers)
            try:
                if cluster is not None:
                    client.wait_for_workers(n_workers, timeout=60)
                n_workers = len(client.scheduler_info().get("workers", {})) or n_workers
                client.run(warm_worker, model)
                startup = time.perf_counter() - start
                futures = [
                    client.submit(
                        evaluate_trial,
                        doc,
                        k,
                        m,
                        model,
                        rerank,
                        key=f"fge-{model}-{k}-{m}-{rerank}-{tid}",
                        retries=retries,
                    )
                    for tid, doc in to_run
                ]
                bar = tqdm(total=len(to_run), unit="trial", disable=not progress, desc="fge", smoothing=0.1)
                for future in as_completed(futures):
                    writer.write(future.result())
                    evaluated += 1
                    bar.update(1)
                bar.close()
            finally:
                client.close()
                if cluster is not None:
                    cluster.close()
        else:
            n_workers = 0
    finally:
        writer.close()
    wall = time.perf_counter() - start
    rows = read_results(out_dir)
    fge_med, at1_med = _medians(rows)
    return BatchSummary(
        trials=len(files),
        evaluated=evaluated,
        skipped=len(files) - len(pending),
        failed=sum(1 for r in rows if r.get("status") != "ok"),
        no_fge=sum(1 for r in rows if r.get("status") == "ok" and r["result"]["fge"] is None),
        wall_s=wall,
        startup_s=startup,
        trials_per_min=evaluated / (wall - startup) * 60.0 if evaluated and wall > startup else 0.0,
        workers=n_workers,
        fge_median=fge_med,
        fge_at_1_median=at1_med,
        out=str(out_dir),
    )
