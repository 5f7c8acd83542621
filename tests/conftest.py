"""Shared fixtures: the real data in ../shared/data, seeded generators, and a real server on loopback."""

from __future__ import annotations

import os
import socket
import tempfile
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import NamedTuple

import httpx
import numpy as np
import pytest
import uvicorn

from service.http.app import create_app
from service.settings import ServiceSettings
from service.state import ServiceState

REPO_ROOT = Path(__file__).resolve().parents[1]


def _shared_data() -> Path:
    override = os.environ.get("SCREWGRASP_SHARED_DATA")
    return Path(override) if override else REPO_ROOT.parent / "shared" / "data"


@pytest.fixture(scope="session")
def real_clouds_dir() -> Path:
    """``shared/data/real_clouds`` beside the checkout (CI lays a copy there); required in CI."""
    path = _shared_data() / "real_clouds"
    if not path.is_dir():
        if os.environ.get("CI"):
            pytest.fail(f"real clouds not found at {path}; set SCREWGRASP_SHARED_DATA")
        pytest.skip(f"real clouds not found at {path} (set SCREWGRASP_SHARED_DATA)")
    return path


@pytest.fixture()
def rng() -> np.random.Generator:
    """A generator with a fixed seed."""
    return np.random.default_rng(12345)


# --- a real server on loopback (HTTP and gRPC) ----------------------------------------------


@pytest.fixture(scope="session")
def loaded_state() -> ServiceState:
    """The planner state with the default network loaded once for the whole session."""
    state = ServiceState()
    state.load("v2")
    return state


def free_port() -> int:
    """A TCP port free on 127.0.0.1 at the time of asking."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Running(NamedTuple):
    """Where a test server listens."""

    url: str  # HTTP base URL
    grpc: str  # gRPC target host:port


@contextmanager
def running_server(settings: ServiceSettings, state: ServiceState | None) -> Iterator[Running]:
    """uvicorn (HTTP) and the gRPC server on free loopback ports, in a background thread."""
    port, grpc_port = free_port(), free_port()
    update: dict[str, object] = {"port": port, "grpc_port": grpc_port}
    if not settings.evaluations_db.is_absolute():  # keep test databases out of the checkout
        update["evaluations_db"] = Path(tempfile.mkdtemp(prefix="screwgrasp-test-")) / settings.evaluations_db
    app = create_app(settings.model_copy(update=update), state=state)
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning", access_log=False))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.time() + 30
    while not server.started:
        if time.time() > deadline:
            raise RuntimeError("uvicorn did not start")
        time.sleep(0.02)
    try:
        yield Running(f"http://127.0.0.1:{port}", f"127.0.0.1:{grpc_port}")
    finally:
        server.should_exit = True
        thread.join(timeout=10)


@pytest.fixture(scope="module")
def server(loaded_state: ServiceState) -> Iterator[Running]:
    """A module's server with small limits (4 MiB bodies, 100k points)."""
    settings = ServiceSettings(max_points=100_000, max_body_bytes=4 * 1024 * 1024)
    with running_server(settings, loaded_state) as running:
        yield running


@pytest.fixture(scope="module")
def base_url(server: Running) -> str:
    """The module server's HTTP base URL."""
    return server.url


@pytest.fixture()
def client(base_url: str) -> Iterator[httpx.Client]:
    """An httpx client on the module server."""
    with httpx.Client(base_url=base_url, timeout=30) as c:
        yield c
