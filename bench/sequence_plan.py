"""What a sequence of screws costs a plan, against the single-screw plan in the same run.

On ``sensor_scene``'s 16 x 6 x 21 cm box (1 mm noise, 2 % strays, ``--points`` points), in process,
the shipped network, p50 of ``--runs`` plans after 3 warm-up plans:

* ``single``: the pivot about the bottom edge (``plan``), scored where it starts;
* ``one segment, no turn``: the same pivot as a sequence of one with no turn (``plan_sequence``;
  the network's, as ``single``);
* ``the pivot's turn``: the pivot by 0.3 rad as one segment, scored along its turn (at 0 and
  0.3 rad, the exact SOCP at every cell: ``service.planner.sequence.turn_motions``);
* ``a pour's turn``: a quarter turn about the long horizontal axis 2 cm above the top (at 0, 30,
  60 and 90 degrees);
* ``three vertical turns``: a turn about the vertical through the box centre, three times (gravity
  stays along -z of {O}: every segment is the network's, at its start);
* ``pivot then pour``: the pivot by 0.3 rad, then 1.5 rad about the box's long horizontal axis
  through its centre (both scored along their turns).

    .venv/bin/python bench/sequence_plan.py [--points 20000] [--runs 30] [--json]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np


def main() -> None:
    """Time each case and print the table (or JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=20000)
    parser.add_argument("--runs", type=int, default=30)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    import torch

    from screwmetric.geometry.screw import screw_from_axis_point
    from screwmetric.geometry.synthetic import sensor_scene
    from service.planner.pipeline import network_scorer, plan, plan_sequence
    from service.planner.task import ScrewSegment
    from service.planner.types import PlanOptions

    torch.set_num_threads(1)
    scene = sensor_scene(extents=(0.16, 0.06, 0.21), n=args.points, noise=0.001, outliers=0.02)
    truth = scene.truth
    scorer = network_scorer()
    pivot = ScrewSegment(truth.screw, 0.3, truth.env)
    up = screw_from_axis_point(truth.rotation[:, 2], truth.center)
    long_axis = screw_from_axis_point(truth.rotation[:, 0], truth.center)
    top = truth.center + truth.rotation[:, 2] * (0.5 * truth.extents[2] + 0.02)
    pour = ScrewSegment(screw_from_axis_point(truth.rotation[:, 0], top), np.pi / 2)
    cases = {
        "single": lambda: plan(scene.points, truth.screw, PlanOptions(env_contacts=truth.env), scorer=scorer),
        "one segment, no turn": lambda: plan_sequence(
            scene.points, [ScrewSegment(truth.screw, 0.0, truth.env)], scorer=scorer
        ),
        "the pivot's turn": lambda: plan_sequence(scene.points, [pivot], scorer=scorer),
        "a pour's turn": lambda: plan_sequence(scene.points, [pour], scorer=scorer),
        "three vertical turns": lambda: plan_sequence(scene.points, [ScrewSegment(up, 1.0)] * 3, scorer=scorer),
        "pivot then pour": lambda: plan_sequence(scene.points, [pivot, ScrewSegment(long_axis, 1.5)], scorer=scorer),
    }
    rows = {}
    for name, run in cases.items():
        for _ in range(3):
            result = run()
        times = []
        for _ in range(args.runs):
            start = time.perf_counter()
            result = run()
            times.append((time.perf_counter() - start) * 1e3)
        seq = result.sequence
        rows[name] = {
            "p50_ms": float(np.median(times)),
            "segments": 1 if seq is None else len(seq.segments),
            "regrasps": 0 if seq is None else seq.regrasps,
            "scorers": [result.scorer] if seq is None else [s.scorer for s in seq.segments],
            "samples": [1] if seq is None else [len(s.turn_angles) for s in seq.segments],
        }
    if args.json:
        print(json.dumps({"points": args.points, "runs": args.runs, "cases": rows}))
        return
    print(f"{args.points} points, p50 of {args.runs} plans")
    for name, row in rows.items():
        print(
            f"{name:>22}: {row['p50_ms']:7.1f} ms  segments {row['segments']}, regrasps {row['regrasps']}, "
            f"scorers {'/'.join(row['scorers'])}, samples {'/'.join(map(str, row['samples']))}"
        )


if __name__ == "__main__":
    main()
