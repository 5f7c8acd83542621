"""The SQLite store of the service's evaluations."""

import pytest

from screwmetric.errors import NotFoundError
from service.errors import status_of
from service.worker.store import EvaluationStore


def _add(store, tid="t"):
    return store.add(trial=b"{}", trial_id=tid, object_name="box", task="pivot", k=10, m=100, backend="in-process")


def test_lifecycle_survives_reopening(tmp_path):
    store = EvaluationStore(tmp_path / "db" / "e.sqlite3")
    a, b = _add(store, "a"), _add(store, "b")
    assert store.get(a).status == "queued" and [e.id for e in store.queued()] == [a, b]
    assert store.claim(a) and not store.claim(a)
    store.finish(a, result={"fge": 1.0})
    assert store.claim(b)
    store.requeue(b)
    assert store.get(b).status == "queued" and store.claim(b)
    store.requeue(a)  # done stays done
    assert store.get(a).status == "done"
    store.close()

    again = EvaluationStore(tmp_path / "db" / "e.sqlite3")  # a restart
    done = again.get(a)
    assert done.status == "done" and done.result == {"fge": 1.0} and done.finished_at is not None
    assert again.get(b).status == "running"
    assert again.requeue_running() == 1 and again.get(b).status == "queued"
    again.finish(b, error={"code": "x", "message": "y", "field": None})
    assert again.get(b).status == "failed" and again.count() == {"done": 1, "failed": 1}


def test_unknown_id(tmp_path):
    with pytest.raises(NotFoundError) as info:
        EvaluationStore(tmp_path / "e.sqlite3").get("nope")
    assert status_of(info.value).http == 404
