"""Whether two checkouts plan the same, bit for bit, on a fixed set of noisy scenes.

12 scenes (three box sizes, 0.5-2 mm noise, 0-5 % strays, 3,000 and 20,000 points, four seeds and
view angles), each planned with both heuristics and re-ranks 0 and 8; every pose matrix, width and
contact, the region, every point's score, the box and the cloud report are kept.

    PYTHONPATH=/tmp/base .venv/bin/python bench/plan_identity.py dump /tmp/base.npz   # the other tree
    .venv/bin/python bench/plan_identity.py dump /tmp/here.npz
    .venv/bin/python bench/plan_identity.py compare /tmp/base.npz /tmp/here.npz     # exit 1 on a difference
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

SCENES = [((0.16, 0.06, 0.21), 0.001, 0.02), ((0.05, 0.05, 0.12), 0.0005, 0.0), ((0.2, 0.07, 0.1), 0.002, 0.05)]


def dump(path: str) -> None:
    """Plan every case and save the results to ``path`` (.npz)."""
    from screwmetric.geometry.synthetic import sensor_scene
    from service.planner.pipeline import plan
    from service.planner.types import PlanOptions

    out: dict[str, np.ndarray] = {}
    cases = [(extents, noise, strays, seed) for seed in range(4) for extents, noise, strays in SCENES]
    for index, (extents, noise, strays, seed) in enumerate(cases):
        n = 20000 if seed % 2 == 0 else 3000
        scene = sensor_scene(extents=extents, n=n, noise=noise, outliers=strays, seed=seed, angle=0.3 * seed)
        for heuristic in ("cells", "random"):
            for rerank in (0, 8):
                key = f"{index}_{heuristic}_{rerank}"
                options = PlanOptions(env_contacts=scene.truth.env, heuristic=heuristic, rerank=rerank)
                try:
                    result = plan(scene.points, scene.truth.screw, options)
                except Exception as exc:  # a refusal is a result too
                    out[f"{key}_error"] = np.array(type(exc).__name__)
                    continue
                out[f"{key}_poses"] = np.array([p.matrix for p in result.poses]).reshape(-1, 4, 4)
                out[f"{key}_widths"] = np.array([p.width for p in result.poses])
                out[f"{key}_contacts"] = np.array([p.contacts for p in result.poses]).reshape(-1, 2, 3)
                out[f"{key}_region"] = result.region_indices
                out[f"{key}_scores"] = result.point_scores
                box = result.bounding_box
                out[f"{key}_box"] = np.concatenate([box.center, box.extents, box.rotation.ravel()])
                out[f"{key}_cloud"] = np.array([result.cloud.kept, result.cloud.outliers])
    np.savez(path, **out)
    print(f"{len(cases)} scenes, {len(out)} arrays -> {path}")


def compare(first: str, second: str) -> int:
    """Print every array that differs; the number of them."""
    a, b = np.load(first), np.load(second)
    bad = 0
    for key in sorted(set(a.files) | set(b.files)):
        if key not in a.files or key not in b.files:
            print(f"only in one: {key}")
            bad += 1
            continue
        x, y = a[key], b[key]
        if x.dtype.kind in "US" or y.dtype.kind in "US":
            same = str(x) == str(y)
        else:
            same = x.shape == y.shape and bool(np.array_equal(x, y, equal_nan=True))
        if not same:
            print(f"differs: {key}")
            bad += 1
    print(f"{bad} of {len(a.files)} arrays differ")
    return bad


def main() -> None:
    """``dump OUT`` or ``compare A B``."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("dump").add_argument("out")
    cmp = sub.add_parser("compare")
    cmp.add_argument("first")
    cmp.add_argument("second")
    args = parser.parse_args()
    if args.command == "dump":
        dump(args.out)
    else:
        sys.exit(1 if compare(args.first, args.second) else 0)


if __name__ == "__main__":
    main()
