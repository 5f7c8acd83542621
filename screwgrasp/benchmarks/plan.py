"""``screwgrasp bench plan``: in-process planner latency on a synthetic box of N points."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, replace
from typing import Any, cast

import numpy as np
import orjson

from models.names import DEFAULT_MODEL
from screwmetric.geometry.synthetic import sensor_scene
from service.convert import plan_result_to_body
from service.planner.pipeline import network_scorer, plan
from service.planner.types import CloudFilter, PlanOptions
from service.schemas import INCLUDE_PARTS
from service.settings import DEFAULT_TORCH_THREADS
from service.state import freeze_heap


@dataclass(frozen=True)
class PlanBenchmark:
    """Measured planner latency.

    Attributes:
        points: Points on the object (strays come on top).
        noise: Gaussian noise on every point, metres.
        outliers: Stray points within 3 cm of the box, as a fraction of ``points``.
        cloud_filter: The plan's ``cloud_filter``.
        rerank: The plan's ``rerank``.
        runs: Timed runs (after 5 warm-up runs).
        model: Network used.
        threads: torch intra-op threads (the service's default unless asked otherwise).
        p50_ms: Median wall time of one ``plan`` call, ms.
        p99_ms: 99th percentile, ms.
        stages_ms: Median of each stage, ms.
        response_bytes: The plan's HTTP/CLI JSON body at the default (lean) ``include``, bytes.
        response_bytes_all: The same with every heavy part included (``grid``, ``region_points``,
            ``point_scores``), bytes.
        poses: Poses in that body.
    """

    points: int
    noise: float
    outliers: float
    cloud_filter: str
    rerank: int
    runs: int
    model: str
    threads: int
    p50_ms: float
    p99_ms: float
    stages_ms: dict[str, float]
    response_bytes: int
    response_bytes_all: int
    poses: int

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form."""
        return asdict(self)


def run_plan_benchmark(
    points: int = 20000,
    runs: int = 50,
    model: str = DEFAULT_MODEL,
    *,
    noise: float = 0.001,
    outliers: float = 0.0,
    cloud_filter: str = "robust",
    rerank: int | None = None,
    threads: int = DEFAULT_TORCH_THREADS,
) -> PlanBenchmark:
    """Time ``plan`` (network scorer, pivot with table contacts) on a 16 x 6 x 21 cm box.

    The sizes are of the last plan's response body as the service sends it (orjson, compact).

    The cloud is :func:`~screwmetric.geometry.synthetic.sensor_scene`'s: ``points`` on the seen
    faces with ``noise``, plus ``outliers`` x ``points`` strays. ``rerank``: the plan option
    (``None``: its default). ``threads``: torch's intra-op threads while timing (the service
    runs with :data:`~service.settings.DEFAULT_TORCH_THREADS`); restored afterwards. After five
    plans the heap is frozen as the service freezes it once ready
    (:func:`~service.state.freeze_heap`).
    """
    import torch

    scene = sensor_scene(extents=(0.16, 0.06, 0.21), n=points, noise=noise, outliers=outliers)
    scorer = network_scorer(model)
    options = PlanOptions(env_contacts=scene.truth.env, cloud_filter=cast(CloudFilter, cloud_filter))
    if rerank is not None:
        options = replace(options, rerank=rerank)
    previous = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        for _ in range(5):
            plan(scene.points, scene.truth.screw, options, scorer=scorer)
        freeze_heap()  # as the service does once it is ready
        totals, stages = [], []
        for _ in range(runs):
            start = time.perf_counter()
            result = plan(scene.points, scene.truth.screw, options, scorer=scorer)
            totals.append((time.perf_counter() - start) * 1e3)
            stages.append(result.timing_ms)
    finally:
        torch.set_num_threads(previous)
    keys = [k for k in stages[0] if k != "total"]
    lean = orjson.dumps(plan_result_to_body(result, "base"))
    full = orjson.dumps(plan_result_to_body(result, "base", include=INCLUDE_PARTS))
    return PlanBenchmark(
        points=points,
        noise=noise,
        outliers=outliers,
        cloud_filter=cloud_filter,
        rerank=options.rerank,
        runs=runs,
        model=model,
        threads=threads,
        p50_ms=float(np.median(totals)),
        p99_ms=float(np.percentile(totals, 99)),
        stages_ms={k: float(np.median([s[k] for s in stages])) for k in keys},
        response_bytes=len(lean),
        response_bytes_all=len(full),
        poses=len(result.poses),
    )
