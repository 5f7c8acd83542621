"""How many calls a plan makes, and where: the planner's latency is mostly per-call overhead.

Plans the benchmark's cloud (``screwgrasp bench plan``'s: 20,000 points on a 16 x 6 x 21 cm box,
1 mm noise, 2 % strays) after five warm-up plans, with a ``sys.setprofile`` hook counting every
Python-level call and every call of a C function (numpy's functions and methods, Clarabel's solve,
torch's ops), each charged to the innermost function of this repository on the stack; array
operators (``a + b``, indexing) are not calls and are not counted. Prints the calls per plan and
the sites with the most.

    .venv/bin/python bench/plan_calls.py [--plans 10] [--top 25] [--json]
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
from pathlib import Path
from types import FrameType
from typing import Any

ROOT = str(Path(__file__).resolve().parents[1]) + "/"


def _site(frame: FrameType | None) -> str:
    """``path:function`` of the innermost frame of this repository's code (not the venv's)."""
    while frame is not None:
        name = frame.f_code.co_filename
        if name.startswith(ROOT) and "/.venv/" not in name:
            return f"{name[len(ROOT) :]}:{frame.f_code.co_name}"
        frame = frame.f_back
    return "(outside)"


def main() -> None:
    """Count and print."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--plans", type=int, default=10)
    parser.add_argument("--top", type=int, default=25)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    import torch

    from screwmetric.geometry.synthetic import sensor_scene
    from service.planner.pipeline import network_scorer, plan
    from service.planner.types import PlanOptions

    torch.set_num_threads(1)
    scene = sensor_scene(extents=(0.16, 0.06, 0.21), n=20000, noise=0.001, outliers=0.02)
    scorer, options = network_scorer(), PlanOptions(env_contacts=scene.truth.env)
    for _ in range(5):
        plan(scene.points, scene.truth.screw, options, scorer=scorer)
    kinds: collections.Counter[str] = collections.Counter()
    sites: collections.Counter[str] = collections.Counter()

    def count(frame: FrameType, event: str, arg: Any) -> None:
        if event in ("call", "c_call"):
            kinds[event] += 1
            sites[_site(frame)] += 1

    sys.setprofile(count)
    try:
        for _ in range(args.plans):
            plan(scene.points, scene.truth.screw, options, scorer=scorer)
    finally:
        sys.setprofile(None)
    out = {
        "python_calls": kinds["call"] / args.plans,
        "c_calls": kinds["c_call"] / args.plans,
        "sites": {site: n / args.plans for site, n in sites.most_common(args.top)},
    }
    if args.json:
        print(json.dumps(out))
        return
    print(f"per plan: {out['python_calls']:.0f} Python calls, {out['c_calls']:.0f} C calls")
    for site, n in out["sites"].items():
        print(f"{n:7.0f}  {site}")


if __name__ == "__main__":
    main()
