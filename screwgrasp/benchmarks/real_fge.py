"""``screwgrasp bench real-fge``: FGE of the pivot task on the real clouds of shared/data.

For each cloud and each of the two bottom edges perpendicular to the contact faces
(:func:`~screwmetric.geometry.pivot.pivot_task`, on the planner's default robust box), the
single-trial FGE with the real-cloud defaults ``k = 5, m = 50`` and both baselines.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from models.names import DEFAULT_MODEL
from screwmetric.geometry.cloud_io import load_cloud
from screwmetric.geometry.pivot import pivot_task
from service.planner.fge import fge_trial
from service.planner.pipeline import network_scorer
from service.planner.types import PlanOptions

#: The real clouds, by file stem.
REAL_CLOUDS = ("cheezit_cracker_box", "domino_sugar_box")


def run_real_fge(folder: Path, k: int = 5, m: int = 50, model: str = DEFAULT_MODEL) -> list[dict[str, Any]]:
    """One row per cloud and edge: ``{"cloud", "edge", **fge_trial(...).to_dict()}``."""
    rows = []
    for name in REAL_CLOUDS:
        path = folder / f"{name}.ply"
        if not path.exists():
            continue
        points = load_cloud(path).points
        for side, edge in ((1, "+x"), (-1, "-x")):
            task = pivot_task(points, side)
            result = fge_trial(
                points, task.screw, PlanOptions(env_contacts=task.env), k=k, m=m, network=network_scorer(model)
            )
            rows.append({"cloud": name, "edge": edge, **result.to_dict()})
    return rows
