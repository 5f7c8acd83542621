"""The service's evaluations, persisted in SQLite so that a restart of the service loses none.

One row per evaluation: the trial document, k and m, the status (``queued`` -> ``running`` ->
``done`` | ``failed``), the result row of :func:`service.worker.tasks.evaluate_trial` and the
times. The database is opened in WAL mode; every write is its own transaction.
"""

from __future__ import annotations

import sqlite3
import threading
import time
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import orjson

from screwmetric.errors import NotFoundError

Status = Literal["queued", "running", "done", "failed"]

_SCHEMA = """
CREATE TABLE IF NOT EXISTS evaluations (
    id TEXT PRIMARY KEY,
    status TEXT NOT NULL,
    trial_id TEXT NOT NULL,
    object TEXT NOT NULL,
    task TEXT NOT NULL,
    k INTEGER NOT NULL,
    m INTEGER NOT NULL,
    backend TEXT NOT NULL,
    trial BLOB NOT NULL,
    submitted_at REAL NOT NULL,
    started_at REAL,
    finished_at REAL,
    result BLOB,
    error BLOB
)
"""


@dataclass(frozen=True)
class Evaluation:
    """One stored evaluation.

    Attributes:
        id: Its id (a UUID4 hex string).
        status: ``queued``, ``running``, ``done`` or ``failed``.
        trial_id: The trial's own id.
        object: Object name.
        task: Task name.
        k: Network cells.
        m: SOCP cells.
        backend: Where it runs (``in-process`` or ``dask tcp://…``).
        trial: The trial's JSON document.
        submitted_at: Unix time of the submission, seconds.
        started_at: Unix time it was handed to a worker.
        finished_at: Unix time of the result.
        result: The FGE dict once done.
        error: ``{"code", "message", "field"}`` once failed.
    """

    id: str
    status: Status
    trial_id: str
    object: str
    task: str
    k: int
    m: int
    backend: str
    trial: bytes
    submitted_at: float
    started_at: float | None
    finished_at: float | None
    result: dict[str, Any] | None
    error: dict[str, Any] | None


class EvaluationStore:
    """Evaluations in one SQLite file, safe to share between threads.

    Args:
        path: Database file (created with its parent directories).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()
        self._db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=NORMAL")
        self._db.execute(_SCHEMA)

    def close(self) -> None:
        """Close the database."""
        with self._lock:
            self._db.close()

    def add(self, *, trial: bytes, trial_id: str, object_name: str, task: str, k: int, m: int, backend: str) -> str:
        """Store a new queued evaluation and return its id."""
        eid = uuid.uuid4().hex
        with self._lock:
            self._db.execute(
                "INSERT INTO evaluations (id, status, trial_id, object, task, k, m, backend, trial, submitted_at)"
                " VALUES (?, 'queued', ?, ?, ?, ?, ?, ?, ?, ?)",
                (eid, trial_id, object_name, task, k, m, backend, trial, time.time()),
            )
        return eid

    def claim(self, eid: str) -> bool:
        """Move a ``queued`` evaluation to ``running``; False when it was not queued (someone has it)."""
        with self._lock:
            cursor = self._db.execute(
                "UPDATE evaluations SET status = 'running', started_at = ? WHERE id = ? AND status = 'queued'",
                (time.time(), eid),
            )
        return cursor.rowcount == 1

    def requeue(self, eid: str) -> None:
        """Put a ``running`` evaluation back in the queue (its worker or cluster was lost)."""
        with self._lock:
            self._db.execute("UPDATE evaluations SET status = 'queued' WHERE id = ? AND status = 'running'", (eid,))

    def requeue_running(self) -> int:
        """Put every ``running`` evaluation back in the queue (at start-up: its runner is gone)."""
        with self._lock:
            cursor = self._db.execute("UPDATE evaluations SET status = 'queued' WHERE status = 'running'")
        return cursor.rowcount

    def queued(self) -> list[Evaluation]:
        """Evaluations still ``queued``, oldest first."""
        with self._lock:
            rows = self._db.execute(
                "SELECT * FROM evaluations WHERE status = 'queued' ORDER BY submitted_at"
            ).fetchall()
        return [_evaluation(r) for r in rows]

    def finish(self, eid: str, *, result: dict[str, Any] | None = None, error: dict[str, Any] | None = None) -> None:
        """Record the outcome: ``done`` with ``result``, or ``failed`` with ``error``."""
        status = "failed" if error is not None else "done"
        with self._lock:
            self._db.execute(
                "UPDATE evaluations SET status = ?, finished_at = ?, result = ?, error = ? WHERE id = ?",
                (
                    status,
                    time.time(),
                    None if result is None else orjson.dumps(result),
                    None if error is None else orjson.dumps(error),
                    eid,
                ),
            )

    def get(self, eid: str) -> Evaluation:
        """The evaluation ``eid``.

        Raises:
            NotFoundError: no evaluation has that id.
        """
        with self._lock:
            row = self._db.execute("SELECT * FROM evaluations WHERE id = ?", (eid,)).fetchone()
        if row is None:
            raise NotFoundError(f"no evaluation {eid!r}; POST /v1/evaluations returns the id to use", field="id")
        return _evaluation(row)

    def count(self) -> dict[str, int]:
        """Evaluations by status."""
        with self._lock:
            rows = self._db.execute("SELECT status, COUNT(*) FROM evaluations GROUP BY status").fetchall()
        return {str(s): int(n) for s, n in rows}


def _evaluation(row: tuple[Any, ...]) -> Evaluation:
    (eid, status, trial_id, obj, task, k, m, backend, trial, submitted, started, finished, result, error) = row
    return Evaluation(
        id=eid,
        status=status,
        trial_id=trial_id,
        object=obj,
        task=task,
        k=int(k),
        m=int(m),
        backend=backend,
        trial=bytes(trial),
        submitted_at=float(submitted),
        started_at=started,
        finished_at=finished,
        result=None if result is None else orjson.loads(result),
        error=None if error is None else orjson.loads(error),
    )
