"""What re-scoring K candidate grasps costs, in process, against a plan of the same cloud.

A 16 x 7 x 21 cm box of 20,000 points with 1 mm noise and 2 % strays (the plan benchmark's
cloud), candidates drawn at random over its top and its two narrow sides (approaches from above
and from +-x, closing across the 7 cm side, centimetres of jitter along the faces and 2 mm across
them: some collide), scored for the box's pivot. Prints the median of ``--repeats`` runs per K: the whole score and its
stages (ms), and ms per candidate of the finger closing; the plan of the same cloud and task for
scale. Run: ``.venv/bin/python bench/score_cost.py [--json]``.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from screwmetric.geometry.synthetic import sensor_scene
from service.planner.pipeline import network_scorer, plan
from service.planner.rescore import score_grasps
from service.planner.types import PlanOptions


def candidates(k: int, seed: int = 0) -> np.ndarray:
    """``k`` TCP poses about the box at (0.5, 0.1, 0) (its sizes 0.16 x 0.07 x 0.21, yaw 0.6), (k, 4, 4)."""
    rng = np.random.default_rng(seed)
    c, s = np.cos(0.6), np.sin(0.6)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    out = np.empty((k, 4, 4))
    for i in range(k):
        side = rng.integers(3)  # 0: from above, 1: from +x, 2: from -x
        approach = [np.array([0.0, 0.0, -1.0]), -rot[:, 0], rot[:, 0]][side]
        closing = rot[:, 1]
        x = np.cross(closing, approach)
        local = [
            np.array([rng.uniform(-0.07, 0.07), 0.0, 0.21 - rng.uniform(0.0, 0.04)]),
            np.array([0.08 - rng.uniform(0.0, 0.04), 0.0, rng.uniform(0.02, 0.19)]),
            np.array([-0.08 + rng.uniform(0.0, 0.04), 0.0, rng.uniform(0.02, 0.19)]),
        ][side]
        local[1] += rng.normal(0.0, 0.002)  # a generator centres its grasps to a few millimetres
        out[i] = np.eye(4)
        out[i, :3, :3] = np.stack([x, closing, approach], axis=1)
        out[i, :3, 3] = rot @ local + np.array([0.5, 0.1, 0.0])
    return out


def main() -> None:
    """Time the score for K = 10, 100 and 500 candidates, and a plan of the same cloud."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    scene = sensor_scene(n=20000, noise=0.001, outliers=0.02, seed=0)
    opts = PlanOptions(env_contacts=scene.truth.env)
    scorer = network_scorer()
    rows = []
    for k in (10, 100, 500):
        grasps = candidates(k)
        runs = []
        for _ in range(args.repeats + 1):  # the first warms the compiled kernels
            runs.append(score_grasps(scene.points, scene.truth.screw, grasps, opts))
        timing = {s: float(np.median([r.timing_ms[s] for r in runs[1:]])) for s in runs[-1].timing_ms}
        reasons: dict[str, int] = {}
        for c in runs[-1].candidates:
            reasons[c.reason or "graspable"] = reasons.get(c.reason or "graspable", 0) + 1
        rows.append({"k": k, "ms": timing, "contacts_ms_per_candidate": timing["contacts"] / k, "reasons": reasons})
    plans = []
    for _ in range(args.repeats + 1):
        start = time.perf_counter()
        plan(scene.points, scene.truth.screw, opts, scorer=scorer)
        plans.append((time.perf_counter() - start) * 1e3)
    out = {"points": 20000, "score": rows, "plan_ms": float(np.median(plans[1:]))}
    if args.json:
        print(json.dumps(out))  # one line: what `make numbers` reads
        return
    for r in rows:
        t = r["ms"]
        print(
            f"K={r['k']:>4}: total {t['total']:7.1f} ms (contacts {t['contacts']:.1f}, socp {t['socp']:.1f}, "
            f"cloud {t['validate'] + t['condition'] + t['box']:.1f}); {r['contacts_ms_per_candidate']:.2f} ms a "
            f"candidate; {r['reasons']}"
        )
    print(f"a plan of the same cloud and task: {out['plan_ms']:.1f} ms")


if __name__ == "__main__":
    main()
