"""``screwgrasp bench network``: inference time of a shipped model on a batch of contact pairs."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch

from models.registry import DEFAULT_MODEL, load_model


@dataclass(frozen=True)
class NetworkBenchmark:
    """Measured inference times.

    Attributes:
        model: Model name.
        pairs: Contact pairs per call.
        repeats: Timed calls (after 20 warm-up calls).
        threads: torch intra-op threads.
        median_ms: Median wall time of one call (numpy in, numpy out), ms.
        p99_ms: 99th percentile, ms.
    """

    model: str
    pairs: int
    repeats: int
    threads: int
    median_ms: float
    p99_ms: float

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form."""
        return asdict(self)


def run_network_benchmark(model: str = DEFAULT_MODEL, pairs: int = 1000, repeats: int = 300) -> NetworkBenchmark:
    """Time ``LoadedModel.score`` on ``pairs`` random feature rows."""
    loaded = load_model(model)
    rng = np.random.default_rng(0)
    features = rng.uniform(-0.1, 0.1, (pairs, 12)).astype(np.float32)
    for _ in range(20):
        loaded.score(features)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        loaded.score(features)
        times.append(time.perf_counter() - start)
    ms = np.asarray(times) * 1e3
    return NetworkBenchmark(
        model, pairs, repeats, torch.get_num_threads(), float(np.median(ms)), float(np.percentile(ms, 99))
    )
