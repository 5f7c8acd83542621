"""The outlier filter's two voxel-grid forms, timed on a compact cloud and on one with strays a metre out.

    .venv/bin/python bench/voxel_forms.py [--json]

Each cloud runs the filter's voxel work (the density test and the detached pieces,
:mod:`screwmetric.geometry.voxels`) with every grid forced dense, then forced compact; medians of
20 runs after one. The clouds: the plan benchmark's box (20,000 points, 1 mm noise, strays within
3 cm) and an 8,000-point box whose 15 % strays reach a metre out, as a depth camera's flying pixels
against a far background do.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from screwmetric.geometry import voxels
from screwmetric.geometry.cloud import validate_points
from screwmetric.geometry.outliers import density_outliers, detached_pieces, neighbourhood_density
from screwmetric.geometry.synthetic import sensor_scene


def _filter_ms(points: np.ndarray) -> float:
    def once() -> None:
        density = neighbourhood_density(points)
        detached_pieces(density, ~density_outliers(density))

    once()
    runs = []
    for _ in range(20):
        start = time.perf_counter()
        once()
        runs.append((time.perf_counter() - start) * 1e3)
    return float(np.median(runs))


def main() -> None:
    """Time both forms on both clouds."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    clouds = {
        "compact box, 20,000 points": sensor_scene(n=20000, noise=0.001, outliers=0.02, seed=0).points,
        "box with strays a metre out, 8,000 points": sensor_scene(
            n=8000, noise=0.001, outliers=0.15, outlier_range=1.0, seed=0
        ).points,
    }
    rows = []
    default = voxels.DENSE_CELLS
    try:
        for name, raw in clouds.items():
            points = validate_points(raw)
            cells = int(np.prod(neighbourhood_density(points).grid_shape))
            row = {"cloud": name, "cells": cells, "default": "dense" if cells <= default else "compact"}
            for form, limit in (("dense", 10**12), ("compact", 0)):
                voxels.DENSE_CELLS = limit
                row[f"{form}_ms"] = _filter_ms(points)
            rows.append(row)
    finally:
        voxels.DENSE_CELLS = default
    if args.json:
        print(json.dumps(rows))
        return
    for r in rows:
        print(
            f"{r['cloud']}: {r['cells']:,} voxels; dense {r['dense_ms']:.2f} ms, compact {r['compact_ms']:.2f} ms "
            f"(the default takes the {r['default']} form)"
        )


if __name__ == "__main__":
    main()
