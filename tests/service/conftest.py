"""A real uvicorn server on a loopback port, serving the app with a preloaded planner."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import NamedTuple

import httpx
import pytest
import uvicorn

from service.http.app import create_app
from service.settings import ServiceSettings
from service.state import ServiceState


@pytest.fixture(scope="session")
def loaded_state() -> ServiceState:
    state = ServiceState()
    state.load("v2")
    return state


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Running(NamedTuple):
    url: str  # HTTP base URL
    grpc: str  # gRPC target host:port


@contextmanager
def running_server(settings: ServiceSettings, state: ServiceState | None) -> Iterator[Running]:
    """uvicorn (HTTP) and the gRPC server on free loopback ports, in a background thread."""
    port, grpc_port = free_port(), free_port()
    app = create_app(settings.model_copy(update={"port": port, "grpc_port": grpc_port}), state=state)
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
    settings = ServiceSettings(max_points=100_000, max_body_bytes=4 * 1024 * 1024)
    with running_server(settings, loaded_state) as running:
        yield running


@pytest.fixture(scope="module")
def base_url(server: Running) -> str:
    return server.url


@pytest.fixture()
def client(base_url: str) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=base_url, timeout=30) as c:
        yield c
