"""The evaluation queue on a Dask cluster (the in-process path is covered through HTTP)."""

import time

import pytest

from screwgrasp.benchmarks.trials import synthetic_trial
from service.worker.queue import EvaluationQueue
from service.worker.schemas import EvaluationRequest
from service.worker.store import EvaluationStore
from tests.service.worker.conftest import single_trial_fge


def _wait(store, eid, timeout=90):
    deadline = time.time() + timeout
    while (e := store.get(eid)).status in ("queued", "running"):
        assert time.time() < deadline, e
        time.sleep(0.05)
    return e


def test_dask_backend_runs_and_records(tmp_path):
    from dask.distributed import LocalCluster

    trial = synthetic_trial(2, seed=9, points=1200, task="pivot")
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        store = EvaluationStore(tmp_path / "e.sqlite3")
        queue = EvaluationQueue(store, scheduler=cluster.scheduler_address, poll_s=0.2)
        queue.start()
        try:
            submitted = queue.submit(EvaluationRequest(trial=trial, k=5, m=50))
            assert submitted.backend.startswith("dask tcp://") and submitted.status in ("queued", "running")
            done = _wait(store, submitted.id)
        finally:
            queue.close()
    assert done.status == "done" and (done.k, done.m) == (5, 50)
    assert done.result["fge"] is not None and done.result["k"] == 5


def test_unreachable_scheduler_leaves_evaluations_queued(tmp_path):
    store = EvaluationStore(tmp_path / "e.sqlite3")
    queue = EvaluationQueue(store, scheduler="tcp://127.0.0.1:9", poll_s=60, connect_timeout_s=0.5)
    queue.start()
    try:
        start = time.perf_counter()
        submitted = queue.submit(EvaluationRequest(trial=synthetic_trial(0, points=400)))
        assert time.perf_counter() - start < 0.5  # a request never waits for the scheduler
        time.sleep(1.5)  # the dispatcher tried and failed
    finally:
        queue.close()
    assert submitted.status == "queued" and store.get(submitted.id).status == "queued"


def test_in_process_result_equals_single_trial(tmp_path):
    trial = synthetic_trial(3, seed=9, points=1200)
    store = EvaluationStore(tmp_path / "e.sqlite3")
    queue = EvaluationQueue(store, poll_s=0.2)
    queue.start()
    try:
        done = _wait(store, queue.submit(EvaluationRequest(trial=trial)).id)
    finally:
        queue.close()
    expected = single_trial_fge(trial)
    assert done.status == "done" and done.result["fge"] == pytest.approx(expected["fge"], abs=1e-7)
    assert done.result["baselines"]["centre"]["fge_at_1"] == pytest.approx(
        expected["baselines"]["centre"]["fge_at_1"], abs=1e-7
    )
