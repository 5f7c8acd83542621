"""``screwgrasp model eval``: shipped models scored on fresh cuboids labelled by the SOCP."""

from __future__ import annotations

import tempfile
from typing import Any

import numpy as np

from models.data.generate import generate_dataset, load_dataset
from models.features import FEATURE_NAMES
from models.metrics import group_metrics
from models.registry import available_models, load_model

#: Default seed of evaluation cuboids; the shipped weights were trained on seed 0.
EVAL_SEED = 1000


def evaluate_models(
    family: str,
    *,
    cuboids: int = 20,
    seed: int = EVAL_SEED,
    draws: int | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    models: list[str] | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Generate ``cuboids`` fresh cuboids of ``family``, label them, and score every model on them.

    Args:
        family: ``v1``, ``v2`` or ``v3``.
        cuboids: Number of fresh cuboids.
        seed: Their seed (use one the models were not trained on; training used 0).
        draws: Friction draws (the family's default when ``None``).
        workers: LocalCluster worker processes.
        scheduler: Dask scheduler address instead of a LocalCluster.
        models: Model names (all shipped models when ``None``).
        progress: Progress bar while labelling.

    Returns:
        ``{"family", "cuboids", "seed", "groups", "models": {name: {"spearman_median",
        "top10_fraction_median", "groups"}}}``.
    """
    with tempfile.TemporaryDirectory(prefix="screwgrasp-eval-") as tmp:
        generate_dataset(
            family,
            tmp,
            cuboids=cuboids,
            draws=draws,
            seed=seed,
            workers=workers,
            scheduler=scheduler,
            progress=progress,
        )
        data = load_dataset([tmp])
    features = np.stack([data[n] for n in FEATURE_NAMES], axis=1).astype(np.float32)
    results: dict[str, Any] = {}
    groups = 0
    for name in models or available_models():
        scores = load_model(name).score(features)
        gm = group_metrics(data["group_key"], data["label"], scores)
        groups = gm.groups
        results[name] = {
            "spearman_median": gm.spearman_median,
            "top10_fraction_median": gm.top10_fraction_median,
            "groups": gm.groups,
        }
    return {"family": family, "cuboids": cuboids, "seed": seed, "groups": groups, "models": results}
