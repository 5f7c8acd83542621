"""``screwgrasp serve``: HTTP (uvicorn) and gRPC sharing one planner per worker process.

With several workers each process binds the gRPC port too (grpcio sets SO_REUSEPORT), so the
kernel spreads gRPC connections over them as it does HTTP ones.
"""

from __future__ import annotations

from typing import Annotated

import typer


def default_workers() -> int:
    """One worker per CPU this process may run on (its affinity, not the machine's count).

    Each worker is a process with its own planner and one torch thread (``SCREWGRASP_TORCH_THREADS``),
    so one per core uses the cores without oversubscribing them.
    """
    import os

    return max(1, len(os.sched_getaffinity(0)))


def serve(
    host: Annotated[str | None, typer.Option("--host", help="Interface (SCREWGRASP_HOST, default 127.0.0.1).")] = None,
    port: Annotated[int | None, typer.Option("--port", help="HTTP port (SCREWGRASP_PORT, default 8000).")] = None,
    grpc_port: Annotated[
        int | None, typer.Option("--grpc-port", help="gRPC port, 0 for none (SCREWGRASP_GRPC_PORT, default 50051).")
    ] = None,
    workers: Annotated[
        int | None,
        typer.Option("--workers", min=1, help="uvicorn worker processes (default: one per CPU this process may use)."),
    ] = None,
) -> None:
    """Serve HTTP (POST /v1/plan, /v1/metric; GET /v1/model, /healthz, /readyz, /metrics; /docs) and gRPC."""
    import os

    import uvicorn

    from service.settings import ServiceSettings

    if host is not None:
        os.environ["SCREWGRASP_HOST"] = host
    if port is not None:
        os.environ["SCREWGRASP_PORT"] = str(port)
    if grpc_port is not None:
        os.environ["SCREWGRASP_GRPC_PORT"] = str(grpc_port)
    settings = ServiceSettings()  # validated here, before anything starts
    uvicorn.run(
        "service.http.app:create_app",
        factory=True,
        host=settings.host,
        port=settings.port,
        workers=workers or default_workers(),
        log_level="warning",
        access_log=False,
    )
