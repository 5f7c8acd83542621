"""``screwgrasp serve``: the HTTP service on uvicorn (the planner loaded once per worker)."""

from __future__ import annotations

from typing import Annotated

import typer


def serve(
    host: Annotated[str | None, typer.Option("--host", help="Interface (SCREWGRASP_HOST, default 127.0.0.1).")] = None,
    port: Annotated[int | None, typer.Option("--port", help="HTTP port (SCREWGRASP_PORT, default 8000).")] = None,
    workers: Annotated[int, typer.Option("--workers", min=1, help="uvicorn worker processes.")] = 1,
) -> None:
    """Serve POST /v1/plan, /v1/metric, GET /v1/model, /healthz, /readyz, /metrics (OpenAPI at /docs)."""
    import os

    import uvicorn

    from service.settings import ServiceSettings

    if host is not None:
        os.environ["SCREWGRASP_HOST"] = host
    if port is not None:
        os.environ["SCREWGRASP_PORT"] = str(port)
    settings = ServiceSettings()  # validated here, before anything starts
    uvicorn.run(
        "service.http.app:create_app",
        factory=True,
        host=settings.host,
        port=settings.port,
        workers=workers,
        log_level="warning",
        access_log=False,
    )
