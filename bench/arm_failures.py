"""How each arm of an executed study fared, per task: successes and what the failures were.

    .venv/bin/python bench/arm_failures.py OUT [OUT ...] [--tasks pivot,pour_heavy,...]

Reads the trial files under each ``OUT/trials/`` (a ``screwgrasp sim run`` output: ``make
numbers``' ``out/numbers/loaded-S``, ``rescore-S``, or an experiment's) and counts, per task and
arm (ours, the centre and top-down baselines, the antipodal sampler's own order and its grasps
re-ranked by ``score``), over all the directories given: successes; failures of physics (turned
short, dropped, slipped in the hand: what the metric is about) and of execution (no feasible
grasp, the way to the pre-grasp, the fingers not both touching; a plan without any pose is told
apart, with the surface too steep for the pads where its ``pose_checks`` said so). Also, per arm, the totals over
the tasks asked, and how many trials the re-ranked order won that the sampler's lost and the
other way round. JSON on stdout.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

ARMS = {
    "ours": "outcome",
    "centre": "baseline_outcome",
    "top_down": "top_down_outcome",
    "antipodal": "antipodal_outcome",
    "antipodal_scored": "antipodal_scored_outcome",
}


def cause(outcome: dict[str, Any]) -> str:
    """A trial's result for one arm: ``success`` or the failure's cause."""
    if outcome["success"]:
        return "success"
    stage, reason = outcome.get("stage"), outcome.get("reason", "")
    if stage in ("done", "task"):
        if outcome.get("dropped"):
            return "dropped"
        return "turned short" if "turned" in reason else "slipped"
    if stage == "plan" or "reachable" in reason:
        # a plan without a pose says why since 2026-12-21 (its pose_checks, in the reason)
        if "on a surface too steep" in reason and "0 of 0 feasible" in reason:
            return "no feasible grasp: no pose, the surface too steep for the pads"
        return "no feasible grasp: no pose" if reason.startswith("none of the 0 poses") else "no feasible grasp"
    return "the fingers" if stage == "grasp" else "the way to the pre-grasp"


def main() -> None:
    """Count and print."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("out", nargs="+", type=Path)
    parser.add_argument("--tasks", default=None, help="Comma-separated tasks for the totals (default: all).")
    args = parser.parse_args()
    asked = set(args.tasks.split(",")) if args.tasks else None
    per_task: dict[str, dict[str, Counter[str]]] = defaultdict(lambda: defaultdict(Counter))
    totals: dict[str, Counter[str]] = defaultdict(Counter)
    won: Counter[str] = Counter()
    for out in args.out:
        for path in sorted(out.glob("trials/*.json")):
            trial = json.loads(path.read_text())
            task, meta = trial["task"], trial["meta"]
            results = {arm: cause(meta[key]) for arm, key in ARMS.items() if key in meta}
            for arm, result in results.items():
                per_task[task][arm][result] += 1
                if asked is None or task in asked:
                    totals[arm][result] += 1
            if (asked is None or task in asked) and {"antipodal", "antipodal_scored"} <= results.keys():
                sampler, scored = results["antipodal"] == "success", results["antipodal_scored"] == "success"
                if sampler != scored:
                    won["re-ranked won" if scored else "sampler won"] += 1
    report = {
        "tasks": {t: {a: dict(c) for a, c in arms.items()} for t, arms in sorted(per_task.items())},
        "totals": {a: dict(c) for a, c in totals.items()},
        "antipodal trials won": dict(won),
    }
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
