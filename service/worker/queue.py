"""The service's evaluation queue: trials from ``POST /v1/evaluations`` run on Dask or in-process.

With ``SCREWGRASP_DASK_SCHEDULER`` set, each evaluation is one Dask task (the same
:func:`~service.worker.tasks.evaluate_trial` as ``screwgrasp fge run``) on that cluster, retried
when its worker dies; otherwise a small thread pool in the service process runs them. Either way
the :class:`~service.worker.store.EvaluationStore` holds every evaluation and its outcome: at
start-up the queue puts back what was running when the service stopped and dispatches whatever is
queued, so a restart loses none. A scheduler that cannot be reached leaves evaluations queued; a
background loop dispatches them once it answers.
"""

from __future__ import annotations

import logging
import threading
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

from models.names import DEFAULT_MODEL
from screwmetric.errors import InvalidInputError
from service.worker.convert import trial_to_domain
from service.worker.schemas import EvaluationRequest
from service.worker.store import Evaluation, EvaluationStore
from service.worker.tasks import evaluate_trial

log = logging.getLogger("screwgrasp.evaluations")


class EvaluationQueue:
    """Runs stored evaluations and records their outcome.

    Args:
        store: Where evaluations live.
        model: Shipped network the evaluations score.
        scheduler: Dask scheduler address; ``None`` runs evaluations in this process.
        threads: In-process worker threads (without a scheduler).
        retries: Dask retries of a failing task.
        poll_s: How often queued evaluations are retried when a dispatch failed, seconds.
        connect_timeout_s: How long a connection to the scheduler may take, seconds.

    Submitting stores the evaluation and wakes one dispatcher thread, so a request never waits
    for Dask; the dispatcher hands every queued evaluation to the pool or the cluster.
    """

    def __init__(
        self,
        store: EvaluationStore,
        *,
        model: str = DEFAULT_MODEL,
        scheduler: str | None = None,
        threads: int = 1,
        retries: int = 3,
        poll_s: float = 5.0,
        connect_timeout_s: float = 10.0,
    ) -> None:
        self.store = store
        self.model = model
        self.scheduler = scheduler
        self.backend = f"dask {scheduler}" if scheduler else "in-process"
        self.retries = retries
        self.poll_s = poll_s
        self._threads = threads
        self._executor: ThreadPoolExecutor | None = None
        self._client: Any = None
        self._futures: dict[str, Any] = {}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._wake = threading.Event()
        self.connect_timeout_s = connect_timeout_s
        self._poller: threading.Thread | None = None

    # --- lifecycle -------------------------------------------------------------------------------
    def start(self) -> None:
        """Requeue what was running before a restart and start dispatching."""
        requeued = self.store.requeue_running()
        if requeued:
            log.info("requeued evaluations after a restart", extra={"count": requeued})
        if self.scheduler is None:
            self._executor = ThreadPoolExecutor(max_workers=self._threads, thread_name_prefix="fge-eval")
        self._poller = threading.Thread(target=self._poll, name="fge-dispatch", daemon=True)
        self._poller.start()

    def close(self) -> None:
        """Stop dispatching. Running in-process evaluations finish; unstarted ones stay queued."""
        self._stop.set()
        self._wake.set()
        if self._poller is not None:
            self._poller.join(timeout=2 * self.poll_s)
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)
        with self._lock:
            client, self._client = self._client, None
            self._futures.clear()
        if client is not None:
            client.close()

    # --- submitting ------------------------------------------------------------------------------
    def submit(self, request: EvaluationRequest) -> Evaluation:
        """Validate a trial, store it as queued and wake the dispatcher.

        Raises:
            InvalidInputError: the trial's cloud or screw is invalid, or ``m <= k``.
        """
        trial = trial_to_domain(request.trial)
        k, m = trial.k_m(request.k, request.m)
        if m <= k:
            raise InvalidInputError(f"need k < m, got k={k}, m={m}", field="m")
        eid = self.store.add(
            trial=request.trial.model_dump_json().encode(),
            trial_id=trial.trial_id,
            object_name=trial.object,
            task=trial.task,
            k=k,
            m=m,
            backend=self.backend,
        )
        self._wake.set()
        return self.store.get(eid)

    def _dispatch(self, evaluation: Evaluation) -> None:
        if self._stop.is_set():
            return
        if self.scheduler is None:
            if self._executor is None or not self.store.claim(evaluation.id):
                return
            self._executor.submit(self._run_local, evaluation)
            return
        client = self._dask()
        if client is None or not self.store.claim(evaluation.id):
            return
        future = client.submit(
            evaluate_trial,
            evaluation.trial,
            evaluation.k,
            evaluation.m,
            self.model,
            key=f"evaluation-{evaluation.id}",
            retries=self.retries,
            pure=False,
        )
        with self._lock:
            self._futures[evaluation.id] = future
        future.add_done_callback(lambda f, eid=evaluation.id: self._dask_done(eid, f))

    def _dask(self) -> Any:
        with self._lock:
            if self._client is not None and self._client.status not in ("closing", "closed"):
                return self._client
        try:
            from dask.distributed import Client

            client = Client(self.scheduler, timeout=self.connect_timeout_s, set_as_default=False)
        except (OSError, TimeoutError) as exc:
            log.warning("Dask scheduler unreachable; evaluations stay queued", extra={"error": str(exc)})
            return None
        with self._lock:
            self._client = client
        return client

    def _poll(self) -> None:
        while not self._stop.is_set():
            try:
                for evaluation in self.store.queued():
                    self._dispatch(evaluation)
            except Exception:  # the loop must survive a bad row or a lost scheduler
                log.exception("dispatching queued evaluations failed")
            self._wake.wait(self.poll_s)
            self._wake.clear()

    # --- outcomes --------------------------------------------------------------------------------
    def _record(self, eid: str, row: dict[str, Any]) -> None:
        if row.get("status") == "ok":
            self.store.finish(eid, result=row["result"])
        else:
            self.store.finish(eid, error=row.get("error") or {"code": "error", "message": "unknown", "field": None})

    def _run_local(self, evaluation: Evaluation) -> None:
        try:
            row = evaluate_trial(evaluation.trial, evaluation.k, evaluation.m, self.model)
        except Exception as exc:  # recorded for the caller to read; the pool thread stays alive
            log.exception("evaluation failed", extra={"evaluation": evaluation.id})
            self.store.finish(evaluation.id, error={"code": "worker_error", "message": str(exc), "field": None})
            return
        self._record(evaluation.id, row)

    def _dask_done(self, eid: str, future: Future[Any]) -> None:
        with self._lock:
            self._futures.pop(eid, None)
        if self._stop.is_set():
            return  # left running: requeued at the next start-up
        if future.cancelled():  # the connection to the cluster was lost: try again
            self.store.requeue(eid)
            self._wake.set()
            return
        try:
            row = future.result()
        except Exception as exc:  # the task failed on every retry
            self.store.finish(eid, error={"code": "worker_error", "message": str(exc), "field": None})
            return
        self._record(eid, row)
