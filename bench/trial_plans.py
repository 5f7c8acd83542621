"""Plan the clouds of recorded trials again, in process: each stage's time over real sensor clouds.

    .venv/bin/python bench/trial_plans.py out/numbers/rescore-0 [OUT ...] [--repeats 3] [--dump F.npz]
        [--against BASE.npz] [--json]

Reads every trial file under each ``OUT/trials/`` (a ``screwgrasp sim run`` output: the harness's
D415 clouds, flying pixels and all) as the FGE worker reads it (the cloud and the plan request it
recorded: screw, up, table contacts; a trial records no load and no turn, so each plans as one
screw), plans it ``--repeats`` times after one warm-up plan and keeps each stage's median. Prints,
per stage, the median and the largest over the trials, how many trials' conditioning took over
10 ms, and the five that took longest. ``--dump`` saves every trial's poses and region for
``bench/plan_identity.py compare`` (run it in two checkouts, ``PYTHONPATH`` set to the other one).
``--against BASE.npz`` (another tree's ``--dump`` of the same trials) lists the trials whose top
pose differs from BASE's, with each trial's recorded outcome (``meta.success``), and counts them:
which executed trials a change of the planner could have decided.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np


def main() -> None:
    """Replay, time, print; optionally dump."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("outs", nargs="+", type=Path)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--dump", type=Path)
    parser.add_argument("--against", type=Path)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    from service.planner.pipeline import network_scorer, plan
    from service.worker.convert import trial_to_domain
    from service.worker.trial import read_trial

    scorer = network_scorer()
    files = sorted(f for out in args.outs for f in (out / "trials").glob("*.json"))
    stages: dict[str, list[float]] = {}
    conditioning: list[tuple[float, str, int]] = []
    dumped: dict[str, np.ndarray] = {}
    succeeded: dict[str, bool | None] = {}
    for path in files:
        succeeded[path.stem] = json.loads(path.read_text()).get("meta", {}).get("success")
        trial = trial_to_domain(read_trial(path))
        plan(trial.points, trial.screw, trial.options, scorer=scorer)
        runs = [plan(trial.points, trial.screw, trial.options, scorer=scorer) for _ in range(args.repeats)]
        for stage in runs[0].timing_ms:
            stages.setdefault(stage, []).append(float(np.median([r.timing_ms[stage] for r in runs])))
        conditioning.append((stages["condition"][-1], path.stem, int(trial.points.shape[0])))
        result = runs[-1]
        dumped[f"{path.stem}_poses"] = np.array([p.matrix for p in result.poses]).reshape(-1, 4, 4)
        dumped[f"{path.stem}_region"] = result.region_indices
        dumped[f"{path.stem}_kept"] = np.array([result.cloud.kept, result.cloud.outliers])
    if args.dump:
        np.savez(args.dump, **dumped)
    summary: dict[str, Any] = {
        "trials": len(files),
        "stages_ms": {
            stage: {"median": float(np.median(v)), "max": float(np.max(v))} for stage, v in stages.items() if v
        },
        "conditioning_over_10_ms": sum(ms > 10.0 for ms, _, _ in conditioning),
        "slowest_conditioning": [
            {"trial": name, "points": n, "condition_ms": ms} for ms, name, n in sorted(conditioning, reverse=True)[:5]
        ],
    }
    if args.against:
        summary["top_pose_changed"] = _changed_tops(np.load(args.against), dumped, succeeded)
    if args.json:
        print(json.dumps(summary))
        return
    print(f"{summary['trials']} trials, medians of {args.repeats} plans each")
    for stage, v in summary["stages_ms"].items():
        print(f"  {stage:10s} median {v['median']:7.2f} ms   max {v['max']:7.2f} ms")
    print(f"  conditioning over 10 ms in {summary['conditioning_over_10_ms']} trials")
    for row in summary["slowest_conditioning"]:
        print(f"  slowest conditioning: {row['trial']} ({row['points']} points) {row['condition_ms']:.1f} ms")
    if args.against:
        changed = summary["top_pose_changed"]
        held = sum(bool(row["success"]) for row in changed)
        print(f"  top pose differs from {args.against} in {len(changed)} of {len(files)} trials ({held} succeeded)")
        for row in changed:
            counts = f"poses {row['poses_base']} -> {row['poses']}"
            print(f"    {row['trial']}: {counts}, moved {row['moved_mm']} mm, success {row['success']}")


def _changed_tops(base: Any, dumped: dict[str, np.ndarray], succeeded: dict[str, bool | None]) -> list[dict[str, Any]]:
    """The trials whose top pose is not the same as ``base``'s (bit for bit): their pose counts and outcome."""
    rows = []
    for stem, success in succeeded.items():
        poses, before = dumped[f"{stem}_poses"], base[f"{stem}_poses"]
        if poses.shape[0] and before.shape[0] and np.array_equal(poses[0], before[0]):
            continue
        if not poses.shape[0] and not before.shape[0]:
            continue
        moved = (
            float(np.linalg.norm(poses[0][:3, 3] - before[0][:3, 3])) * 1e3
            if poses.shape[0] and before.shape[0]
            else None
        )
        rows.append(
            {
                "trial": stem,
                "poses_base": int(before.shape[0]),
                "poses": int(poses.shape[0]),
                "moved_mm": None if moved is None else round(moved, 1),
                "success": success,
            }
        )
    return rows


if __name__ == "__main__":
    sys.exit(main())
