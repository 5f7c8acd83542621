"""A study end to end: the harness against a service, then the FGE worker and the report.

``screwgrasp sim run`` and ``screwgrasp demo`` call :func:`run_study`; the demo with small
embedded defaults. When no server is given, one is started on loopback in a child process
(:func:`screwgrasp.local_service.local_service`), so that the harness reaches it over HTTP (or
gRPC) exactly as a robot controller would.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from screwgrasp.local_service import local_service
from sim_harness.study import Study, StudyConfig, StudySummary


@dataclass(frozen=True)
class StudyRun:
    """What :func:`run_study` produced.

    Attributes:
        summary: Success per task for ours and the baseline.
        fge: The FGE batch summary (None without ``evaluate``).
        report: The FGE report (None without ``evaluate``).
        service_check: One trial evaluated through ``POST /v1/evaluations`` (None when not asked).
        out: Output directory.
        wall_s: Seconds, start to end.
    """

    summary: StudySummary
    fge: dict[str, Any] | None
    report: dict[str, Any] | None
    service_check: dict[str, Any] | None
    out: str
    wall_s: float


@contextmanager
def _server(server: str | None, out: Path, grpc: bool) -> Iterator[tuple[str, str | None]]:
    if server:
        yield server, None
        return
    with local_service(out / "service", grpc=grpc) as where:
        yield where


def run_study(
    config: StudyConfig,
    out: str | Path,
    *,
    server: str | None = None,
    transport: str = "http",
    grpc_target: str | None = None,
    token: str | None = None,
    evaluate: bool = True,
    scheduler: str | None = None,
    workers: int | None = None,
    check_service: bool = False,
    rerun: str | Path | None = None,
    progress: Callable[[str], None] | None = None,
) -> StudyRun:
    """Run the harness, then (``evaluate``) the FGE worker on its trials and the report.

    Args:
        config: What the harness runs.
        out: Output directory: ``trials/``, ``summary.*``, ``fge/`` (results and report).
        server: The service's HTTP URL; ``None`` starts one on loopback.
        transport: ``http`` or ``grpc`` for the plan requests.
        grpc_target: ``host:port`` of the gRPC server (with ``server``; a local one serves gRPC).
        token: Bearer token of the service.
        evaluate: Run ``fge run`` and ``fge report`` on the trials.
        scheduler: Dask scheduler for the FGE run (default: a LocalCluster).
        workers: LocalCluster workers.
        check_service: Also evaluate the first trial through ``POST /v1/evaluations``.
        rerun: Write a Rerun recording of every trial here.
        progress: Called with a line per step.
    """
    from screwgrasp_client import GraspClient

    from service.worker.batch import run_batch
    from service.worker.report import build_report
    from sim_harness.recording import StudyRecording

    say = progress or (lambda line: None)
    out_dir = Path(out)
    start = time.perf_counter()
    recording = StudyRecording(rerun) if rerun else None
    service_check = None
    with _server(server, out_dir, transport == "grpc") as (url, local_grpc):
        say(f"service: {url}")
        with GraspClient(url, token=token, timeout=60.0) as http:
            if transport == "grpc":
                from screwgrasp_client.grpc import GrpcGraspClient

                target = grpc_target or local_grpc or "127.0.0.1:50051"
                with GrpcGraspClient(target, token=token) as planner:
                    summary = Study(planner, out_dir, config, recording=recording, progress=say).run()
            else:
                summary = Study(http, out_dir, config, recording=recording, progress=say).run()
            if check_service:
                service_check = _check_service(http, out_dir)
    if recording is not None:
        recording.close()
    fge = report = None
    if evaluate:
        say("FGE worker: evaluating the trials")
        batch = run_batch(out_dir / "trials", out_dir / "fge", scheduler=scheduler, workers=workers, progress=False)
        fge = batch.to_dict()
        report = build_report(out_dir / "fge", title="screwgrasp study").to_dict()
    return StudyRun(summary, fge, report, service_check, str(out_dir), time.perf_counter() - start)


def _check_service(client: Any, out: Path) -> dict[str, Any]:
    """Evaluate the first trial file through the service's queue; returns its id, status and FGE."""
    import json

    first = sorted((out / "trials").glob("*.json"))[0]
    trial = json.loads(first.read_text())
    done = client.wait_evaluation(client.submit_evaluation(trial).id, timeout=120)
    return {
        "trial_id": done.trial_id,
        "status": done.status,
        "backend": done.backend,
        "fge": done.fge,
        "fge_at_1": done.fge_at_1,
    }
