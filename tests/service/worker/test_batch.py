"""``screwgrasp fge run``: batch results equal single-trial FGE; stops, reruns and dead workers lose nothing."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import orjson
import pytest

from screwmetric.errors import InvalidInputError
from service.worker.batch import read_results, results_path, run_batch
from tests.service.worker.conftest import make_trials, single_trial_fge

REPO = Path(__file__).resolve().parents[3]


def _by_id(out: Path) -> dict[str, dict]:
    rows = read_results(out)
    ids = [r["trial_id"] for r in rows]
    assert len(ids) == len(set(ids)), "a trial was written twice"
    return {r["trial_id"]: r for r in rows}


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in d.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}."))
        elif isinstance(value, (list, tuple)):
            out.update({f"{prefix}{key}.{i}": v for i, v in enumerate(value)})
        else:
            out[prefix + key] = value
    return out


def _assert_matches(rows: dict[str, dict], expected: dict[str, dict]) -> None:
    assert set(rows) == set(expected)
    for tid, row in rows.items():
        assert row["status"] == "ok", row
        assert _flat(row["result"]) == pytest.approx(_flat(expected[tid]), abs=1e-7), tid


def test_batch_equals_single_trial_and_a_rerun_skips(trials_dir, expected, tmp_path):
    out = tmp_path / "out"
    summary = run_batch(trials_dir, out, workers=1, progress=False)
    assert summary.evaluated == len(expected) and summary.skipped == 0 and summary.failed == 0
    assert summary.workers == 1
    rows = _by_id(out)
    # One single-threaded worker evaluates one trial after another once the cluster is up, so the
    # rate cannot beat the trials' own wall times (measured in the worker, row by row).
    busy_s = sum(row["wall_s"] for row in rows.values())
    assert summary.trials_per_min <= 60 * summary.evaluated / busy_s
    _assert_matches(rows, expected)
    for line in results_path(out).read_bytes().splitlines():  # one JSON object a line
        row = orjson.loads(line)
        assert {"trial_id", "object", "task", "status", "result", "k", "m", "model", "wall_s", "worker"} <= set(row)

    again = run_batch(trials_dir, out, workers=1, progress=False)
    assert again.evaluated == 0 and again.skipped == len(expected) and again.workers == 0
    assert _by_id(out) == rows  # nothing redone, nothing rewritten

    with pytest.raises(InvalidInputError, match="other settings"):
        run_batch(trials_dir, out, k=3, m=30, progress=False)


def test_bad_trial_file_is_reported_not_fatal(tmp_path):
    trials = tmp_path / "trials"
    trials.mkdir()
    make_trials(trials, n=1, points=600)
    (trials / "broken.json").write_text('{"format": "screwgrasp.trial", "version": 1}')
    original = next(p for p in trials.glob("*.json") if p.name != "broken.json")
    (trials / "zz-copy.json").write_bytes(original.read_bytes())  # the same trial_id twice
    summary = run_batch(trials, tmp_path / "out", workers=1, progress=False)
    assert summary.evaluated == 3 and summary.failed == 2
    rows = _by_id(tmp_path / "out")
    assert rows["broken"]["status"] == "error" and rows["broken"]["error"]["code"] == "invalid_input"
    assert rows["zz-copy"]["error"]["field"] == "trial_id" and rows[original.stem]["status"] == "ok"
    assert run_batch(trials, tmp_path / "out", workers=1, progress=False).evaluated == 0


def test_a_torn_last_line_is_dropped_and_redone(trials_dir, expected, tmp_path):
    out = tmp_path / "out"
    run_batch(trials_dir, out, workers=1, progress=False)
    lines = results_path(out).read_bytes().splitlines(keepends=True)
    torn = b"".join(lines[:-1]) + lines[-1][: len(lines[-1]) // 2]  # a run killed mid-write
    results_path(out).write_bytes(torn)
    summary = run_batch(trials_dir, out, workers=1, progress=False)
    assert summary.evaluated == 1
    _assert_matches(_by_id(out), expected)


def test_a_killed_run_resumes_without_redoing_finished_trials(tmp_path):
    trials = tmp_path / "trials"
    trials.mkdir()
    made = make_trials(trials, n=10, points=6000)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "screwgrasp", "fge", "run", str(trials), "--out", str(out), "--workers", "1"],
        cwd=REPO,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        deadline = time.time() + 120
        while len(read_results(out)) < 2:
            assert proc.poll() is None, "the run ended before it could be stopped"
            assert time.time() < deadline, "no result within 120 s"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the run, its LocalCluster and its workers
        proc.wait(timeout=30)
    before = _by_id(out)
    assert 2 <= len(before) < len(made)

    summary = run_batch(trials, out, workers=1, progress=False)
    assert summary.skipped == len(before) and summary.evaluated == len(made) - len(before)
    after = _by_id(out)
    for tid, row in before.items():
        assert after[tid] == row  # finished trials were not redone
    _assert_matches(after, {t.trial_id: single_trial_fge(t) for t in made})


def test_killing_a_worker_mid_run_loses_no_trial(tmp_path):
    from dask.distributed import Client, LocalCluster

    trials = tmp_path / "trials"
    trials.mkdir()
    made = make_trials(trials, n=12, points=6000)
    out = tmp_path / "out"
    with (
        LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster,
        Client(cluster) as client,
    ):
        client.wait_for_workers(2, timeout=60)
        pids = client.run(os.getpid)
        result: dict = {}
        runner = threading.Thread(
            target=lambda: result.update(
                summary=run_batch(trials, out, scheduler=cluster.scheduler_address, progress=False)
            )
        )
        runner.start()
        victim = None
        deadline = time.time() + 120
        while victim is None and time.time() < deadline:
            busy = [addr for addr, keys in client.processing().items() if keys]
            if busy and len(read_results(out)) >= 1:
                victim = busy[0]
            time.sleep(0.01)
        assert victim is not None, "no worker was ever busy"
        os.kill(pids[victim], signal.SIGKILL)
        runner.join(timeout=180)
        assert not runner.is_alive()
    summary = result["summary"]
    assert summary.evaluated == len(made) and summary.failed == 0
    _assert_matches(_by_id(out), {t.trial_id: single_trial_fge(t) for t in made})
