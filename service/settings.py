"""Service configuration: environment variables with the ``SCREWGRASP_`` prefix, validated at start-up."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, SecretStr
from pydantic_settings import BaseSettings, SettingsConfigDict

from models.names import DEFAULT_MODEL
from service.admission import DEFAULT_PLAN_CONCURRENCY

#: torch intra-op threads per service process: one, so that concurrent requests (and workers) do not
#: oversubscribe the cores; ``bench plan`` times the planner with the same.
DEFAULT_TORCH_THREADS = 1


class ServiceSettings(BaseSettings):
    """Settings of ``screwgrasp serve`` (each one also ``SCREWGRASP_<NAME>`` in the environment).

    Attributes:
        host: Interface to bind.
        port: HTTP port.
        grpc_port: gRPC port (0: no gRPC server).
        model: Shipped network the planner loads (checksum verified) and warms up at start.
        api_token: When set, every ``/v1`` request needs ``Authorization: Bearer <token>``.
        max_points: Largest cloud accepted (413 above).
        max_body_bytes: Largest request body accepted (413 above).
        request_timeout_s: A plan or metric request taking longer answers 504.
        cors_origins: Origins allowed by CORS; empty (the default) turns CORS off.
        plan_concurrency: Plans one process runs at once; more wait their turn, first come first
            served (:class:`~service.admission.PlanSlots`).
        torch_threads: torch intra-op threads (1 keeps concurrent requests from oversubscribing).
        dask_scheduler: Dask scheduler address (``tcp://host:8786``) that runs ``/v1/evaluations``;
            unset, they run in a thread pool of the service process.
        evaluations_db: SQLite file that keeps every evaluation across restarts.
        evaluation_threads: In-process evaluation threads (without a scheduler).
        log_level: Python logging level of the JSON logs.
    """

    model_config = SettingsConfigDict(env_prefix="SCREWGRASP_", extra="ignore")

    host: str = "127.0.0.1"
    port: int = Field(8000, ge=1, le=65535)
    grpc_port: int = Field(50051, ge=0, le=65535)
    model: str = DEFAULT_MODEL
    api_token: SecretStr | None = None
    max_points: int = Field(1_000_000, ge=50)
    max_body_bytes: int = Field(64 * 1024 * 1024, ge=1024)
    request_timeout_s: float = Field(30.0, gt=0)
    cors_origins: list[str] = Field(default_factory=list)
    plan_concurrency: int = Field(DEFAULT_PLAN_CONCURRENCY, ge=1, le=64)
    torch_threads: int = Field(DEFAULT_TORCH_THREADS, ge=1)
    dask_scheduler: str | None = None
    evaluations_db: Path = Path("screwgrasp-evaluations.sqlite3")
    evaluation_threads: int = Field(1, ge=1, le=16)
    log_level: str = "INFO"
