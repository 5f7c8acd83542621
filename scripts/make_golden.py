"""Write tests/data/golden_network.json: the shipped models' outputs on fixed inputs.

Run after retraining the shipped weights (the golden file pins them):
    .venv/bin/python scripts/make_golden.py
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from models.data.chunks import ChunkSpec, cuboid_screws
from models.features import pair_features
from models.registry import available_models, load_model
from screwmetric.geometry.grid import face_grid

OUT = Path(__file__).resolve().parents[1] / "tests" / "data" / "golden_network.json"


def main() -> None:
    """Features of 32 fixed pairs on fixed cuboids and screws, and every model's scores on them."""
    rows = []
    for index in range(4):
        extents, screws, _ = cuboid_screws(ChunkSpec("v2", index, 424242, 1))
        grid = face_grid(extents, 0.05)
        for task in screws[:2]:
            rows.append(pair_features(grid.contacts[:4], task.screw))
    features = np.concatenate(rows).astype(np.float32)
    outputs, digests = {}, {}
    for name in available_models():
        model = load_model(name)
        outputs[name] = model.score(features).astype(float).tolist()
        digests[name] = model.card["sha256"]
    OUT.write_text(json.dumps({"features": features.tolist(), "outputs": outputs, "sha256": digests}, indent=1) + "\n")
    print(f"wrote {OUT} ({features.shape[0]} rows, models {sorted(outputs)})")


if __name__ == "__main__":
    main()
