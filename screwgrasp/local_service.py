"""The service on loopback for the demo and ``sim run`` without ``--server``: a child process.

``screwgrasp serve`` runs in its own process (as in production: the harness talks to it over
HTTP only), on a free port, with its evaluation database under the study's output directory. The
context manager waits for ``/readyz`` and stops the process on exit.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from models.names import DEFAULT_MODEL
from screwmetric.errors import NotReadyError


def free_port() -> int:
    """A TCP port free on 127.0.0.1 when asked."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def local_service(
    workdir: str | Path, *, model: str = DEFAULT_MODEL, grpc: bool = False, timeout_s: float = 120.0
) -> Iterator[tuple[str, str | None]]:
    """Start ``screwgrasp serve`` on loopback and yield ``(http_url, grpc_target or None)``.

    Args:
        workdir: Where the service's log and evaluation database go (created).
        model: Shipped network the service loads.
        grpc: Also serve gRPC (on another free port).
        timeout_s: How long the service may take to become ready, seconds.

    Raises:
        NotReadyError: it did not become ready in time (its log is in ``workdir/service.log``).
    """
    from screwgrasp_client import GraspClient

    work = Path(workdir)
    work.mkdir(parents=True, exist_ok=True)
    port, grpc_port = free_port(), (free_port() if grpc else 0)
    env = {
        **os.environ,
        "SCREWGRASP_HOST": "127.0.0.1",
        "SCREWGRASP_PORT": str(port),
        "SCREWGRASP_GRPC_PORT": str(grpc_port),
        "SCREWGRASP_MODEL": model,
        "SCREWGRASP_EVALUATIONS_DB": str(work / "evaluations.sqlite3"),
        "SCREWGRASP_LOG_LEVEL": "WARNING",
    }
    log = (work / "service.log").open("ab")
    command = [sys.executable, "-m", "screwgrasp", "serve", "--workers", "1"]  # one client: one process serves it
    proc = subprocess.Popen(command, env=env, stdout=log, stderr=log)
    url = f"http://127.0.0.1:{port}"
    try:
        with GraspClient(url, retries=0, timeout=2.0) as client:
            deadline = time.monotonic() + timeout_s
            while not client.ready():
                if proc.poll() is not None or time.monotonic() > deadline:
                    raise NotReadyError(f"the local service did not become ready; see {work / 'service.log'}")
                time.sleep(0.2)
        yield url, (f"127.0.0.1:{grpc_port}" if grpc else None)
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.close()
