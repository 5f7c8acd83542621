"""``POST /v1/evaluations`` and ``GET /v1/evaluations/{id}`` on a real server, across restarts."""

from __future__ import annotations

import time

import httpx
import pytest

from screwgrasp.benchmarks.trials import synthetic_trial
from service.settings import ServiceSettings
from service.worker.store import EvaluationStore
from tests.conftest import running_server
from tests.service.worker.conftest import single_trial_fge


def _poll(client: httpx.Client, eid: str, timeout: float = 60) -> dict:
    deadline = time.time() + timeout
    while True:
        body = client.get(f"/v1/evaluations/{eid}").json()
        if body["status"] in ("done", "failed"):
            return body
        assert time.time() < deadline, body
        time.sleep(0.05)


@pytest.fixture()
def settings(tmp_path) -> ServiceSettings:
    return ServiceSettings(evaluations_db=tmp_path / "evaluations.sqlite3", max_points=100_000)


def test_submit_poll_and_restart(settings, loaded_state):
    trial = synthetic_trial(4, seed=11, points=1500, task="pivot")
    with running_server(settings, loaded_state) as srv, httpx.Client(base_url=srv.url, timeout=30) as client:
        answer = client.post("/v1/evaluations", json={"trial": trial.model_dump(mode="json")})
        assert answer.status_code == 202, answer.text
        queued = answer.json()
        assert queued["status"] in ("queued", "running") and queued["backend"] == "in-process"
        assert (queued["trial_id"], queued["k"], queued["m"]) == (trial.trial_id, 10, 100)
        done = _poll(client, queued["id"])
    assert done["status"] == "done" and done["finished_at"] >= done["submitted_at"]
    expected = single_trial_fge(trial)
    assert done["result"]["fge"] == pytest.approx(expected["fge"], abs=1e-7)
    assert done["result"]["baselines"]["random"]["fge_at_1"] == pytest.approx(
        expected["baselines"]["random"]["fge_at_1"], abs=1e-7
    )

    with running_server(settings, loaded_state) as srv, httpx.Client(base_url=srv.url, timeout=30) as client:
        after = client.get(f"/v1/evaluations/{queued['id']}").json()
    assert after == done  # the restart lost nothing


def test_evaluations_left_unfinished_run_after_a_restart(settings, loaded_state):
    store = EvaluationStore(settings.evaluations_db)
    trial = synthetic_trial(5, seed=11, points=1500)
    ids = []
    for status in ("queued", "running"):  # a service that stopped before, and during, the run
        eid = store.add(
            trial=trial.model_dump_json().encode(),
            trial_id=trial.trial_id,
            object_name=trial.object,
            task=trial.task,
            k=10,
            m=100,
            backend="in-process",
        )
        if status == "running":
            assert store.claim(eid)
        ids.append(eid)
    store.close()
    with running_server(settings, loaded_state) as srv, httpx.Client(base_url=srv.url, timeout=30) as client:
        results = [_poll(client, eid) for eid in ids]
    assert [r["status"] for r in results] == ["done", "done"]
    assert results[0]["result"] == results[1]["result"]


def test_bad_requests(settings, loaded_state):
    trial = synthetic_trial(0, points=100).model_dump(mode="json")
    with running_server(settings, loaded_state) as srv, httpx.Client(base_url=srv.url, timeout=30) as client:
        missing = client.get("/v1/evaluations/does-not-exist")
        assert missing.status_code == 404 and missing.json()["error"]["code"] == "not_found"
        bad_km = client.post("/v1/evaluations", json={"trial": trial, "k": 10, "m": 10})
        assert bad_km.status_code == 422 and bad_km.json()["error"]["field"] == "m"
        few = {**trial, "cloud": {**trial["cloud"], "count": 99}}
        assert client.post("/v1/evaluations", json={"trial": few}).json()["error"]["code"] == "invalid_points"
        unknown = client.post("/v1/evaluations", json={"trial": {**trial, "colour": 1}})
        assert unknown.status_code == 422
        text = client.post("/v1/evaluations", content=b"x", headers={"content-type": "text/plain"})
        assert text.status_code == 415
        assert client.get("/healthz").status_code == 200  # still serving
