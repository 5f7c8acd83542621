"""How far off a cylinder's axis each executed grasp closed, in radii, and how the trials went.

    .venv/bin/python bench/off_axis.py OUT [OUT ...] [--at-least 0.7] [--json]

For every trial file under each ``OUT/trials/`` (a ``screwgrasp sim run`` output) of a cylinder of
the harness's catalogue (``sim_harness.objects``, whose true radius is half its ``extents[0]``) with
an executed pose among the plan's (``meta.pose_rank``): the distance from the box centre's
vertical to the pose's closing line, in the horizontal plane of the plan's ``object_frame``, over
the true radius. A pad pair closing more than about 0.7 radii off the axis meets a wall leaning
45° or more from it. Prints, per band of that ratio, the trials and how many succeeded, and the
trials at or past ``--at-least``.
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

import numpy as np

BANDS = (0.0, 0.3, 0.5, 0.7, np.inf)


def off_axis(trial: dict, radius: float) -> float | None:
    """The executed pose's closing line's distance from the box's vertical axis over ``radius``."""
    rank = trial["meta"].get("pose_rank")
    poses = trial["response"].get("poses") or []
    if rank is None or not 1 <= rank <= len(poses):
        return None
    pose = poses[rank - 1]
    to_object = np.linalg.inv(np.array(trial["response"]["object_frame"]["matrix"]))
    p = (to_object @ np.r_[pose["position"], 1.0])[:2]
    c = (to_object[:3, :3] @ np.asarray(pose["closing"]))[:2]
    if np.linalg.norm(c) < 1e-9:  # closing along the axis: not a grasp across it
        return None
    c = c / np.linalg.norm(c)
    return float(abs(p[0] * c[1] - p[1] * c[0]) / radius)


def main() -> None:
    """Measure and print."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("outs", nargs="+", type=Path)
    parser.add_argument("--at-least", type=float, default=0.7)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    from sim_harness.objects import CATALOGUE

    radius = {o.name: o.extents[0] / 2 for o in CATALOGUE if o.kind == "cylinder"}
    rows = []
    for out in args.outs:
        for path in sorted((out / "trials").glob("*.json")):
            trial = json.loads(path.read_text())
            if trial["object"] not in radius:
                continue
            ratio = off_axis(trial, radius[trial["object"]])
            if ratio is not None:
                reason = (trial["meta"].get("outcome") or {}).get("reason", "")
                rows.append(
                    {
                        "trial": trial["trial_id"],
                        "ratio": ratio,
                        "success": bool(trial["meta"].get("success")),
                        "reason": reason,
                    }
                )
    bands = []
    for lo, hi in itertools.pairwise(BANDS):
        mine = [r for r in rows if lo <= r["ratio"] < hi]
        bands.append({"from": lo, "to": hi, "trials": len(mine), "succeeded": sum(r["success"] for r in mine)})
    far = sorted((r for r in rows if r["ratio"] >= args.at_least), key=lambda r: -r["ratio"])
    if args.json:
        print(json.dumps({"bands": bands, "far": far}))
        return
    for b in bands:
        print(f"{b['from']:.1f}-{b['to']:.1f} radii off the axis: {b['succeeded']} of {b['trials']} succeeded")
    for r in far:
        print(f"  {r['ratio']:.2f}  {r['trial']}  {'held' if r['success'] else r['reason']}")


if __name__ == "__main__":
    main()
