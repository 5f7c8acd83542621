"""The unit of work of the FGE worker: one trial in, one result row out (a Dask task).

The function takes the trial document itself (not a path), so that it runs on any worker of a
cluster whether or not that machine sees the trial files. Errors of the trial's own making (a
cloud too small, an object too wide) are returned in the row, not raised: they are not retried.
Anything else raises, and Dask retries the task.
"""

from __future__ import annotations

import os
import socket
import time
from dataclasses import replace
from typing import Any

from models.names import DEFAULT_MODEL
from screwmetric.errors import ScrewGraspError
from service.planner.fge import fge_trial
from service.planner.pipeline import network_scorer
from service.state import freeze_heap
from service.worker.convert import trial_to_domain
from service.worker.trial import parse_trial

#: Draws averaged for the random baseline of every trial.
RANDOM_DRAWS = 1000


def evaluate_trial(
    text: str | bytes, k: int | None = None, m: int | None = None, model: str = DEFAULT_MODEL, rerank: int | None = None
) -> dict[str, Any]:
    """FGE of one trial document, as a result row.

    Args:
        text: The trial's JSON document (``screwgrasp.trial`` version 1).
        k: Network cells (the trial's source sets the default: 10 simulated, 5 real).
        m: SOCP cells (100 simulated, 50 real).
        model: Shipped network whose ranking is evaluated.
        rerank: The exact re-rank's cells for every trial (``None``: each trial's own plan option).

    Returns:
        ``{"trial_id", "object", "task", "source", "seed", "k", "m", "model", "status": "ok" |
        "error", "result": FGE dict or None, "error": {"code", "message", "field"} or None,
        "wall_s", "worker", "finished_at", "meta"}``.
    """
    start = time.perf_counter()
    wire = parse_trial(text)
    row: dict[str, Any] = {
        "trial_id": wire.trial_id,
        "object": wire.object,
        "task": wire.task,
        "source": wire.source,
        "seed": wire.seed,
        "model": model,
        "meta": wire.meta,
    }
    try:
        trial = trial_to_domain(wire)
        kk, mm = trial.k_m(k, m)
        options = trial.options if rerank is None else replace(trial.options, rerank=rerank)
        row.update(k=kk, m=mm, rerank=options.rerank)
        result = fge_trial(
            trial.points,
            trial.screw,
            options,
            k=kk,
            m=mm,
            network=network_scorer(model),
            random_draws=RANDOM_DRAWS,
            seed=trial.seed,
        )
        row.update(status="ok", result=result.to_dict(), error=None)
    except ScrewGraspError as exc:
        row.setdefault("k", k)
        row.setdefault("m", m)
        row.update(status="error", result=None, error=exc.to_dict())
    row.update(
        wall_s=time.perf_counter() - start,
        worker=f"{socket.gethostname()}:{os.getpid()}",
        finished_at=time.time(),
    )
    return row


def warm_worker(model: str = DEFAULT_MODEL) -> str:
    """Load (and checksum) the network on this worker before its first trial; returns the worker's name.

    Then the worker's heap is frozen as the service's is (:func:`~service.state.freeze_heap`): a
    trial makes thousands of short-lived objects, and the full collections they set off walked
    the whole start-up heap (docs/fge.md measures what freezing it gains).
    """
    network_scorer(model)
    freeze_heap()
    return f"{socket.gethostname()}:{os.getpid()}"
