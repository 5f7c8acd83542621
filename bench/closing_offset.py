"""How far off the TCP the executed sampler grasps' contacts were, and whether the fingers then both touched.

    .venv/bin/python bench/closing_offset.py OUT_DIR [OUT_DIR ...] [--json]

For each trial of the re-rank arms (``screwgrasp sim run ... --arms ...,antipodal,antipodal_scored``,
issue #15) in the runs named (directories whose name ends in ``-SEED``, the run's ``--seed``),
re-draws the sampler's candidates from the trial's cloud with the trial's generator (the study's
seed and the trial's id, as ``sim_harness.rescore_arms`` does; a trial whose count differs from the
one recorded is left out), closes the fingers on the cloud as ``/v1/score`` does
(``service.planner.rescore.score_grasps``), and takes, for the grasp each arm executed, the offset
of its two contacts' midpoint from the TCP along the closing axis. The Panda's fingers are coupled:
they close symmetrically about the TCP, so the first pad to touch must push the object that far
before the second touches. Prints the executed grasps per band of the offset's size, with how
many failed and how many of those at the grasp itself (the fingers not both touching).
"""

from __future__ import annotations

import argparse
import glob
import itertools
import json
from pathlib import Path
from typing import Any

import numpy as np

#: Bands of the offset's size, millimetres (the last is open).
BANDS_MM = (0.0, 1.0, 2.0, 3.0, 4.0)
ARMS = ("antipodal", "antipodal_scored")


def offsets(run: Path) -> list[dict[str, Any]]:
    """One row per executed grasp of each arm of ``run``'s trials: offset (mm), outcome."""
    from service.convert import plan_params_to_domain
    from service.planner.rescore import score_grasps
    from service.schemas import PlanParams
    from service.worker.convert import trial_to_domain
    from service.worker.trial import read_trial
    from sim_harness.antipodal import AntipodalSampler
    from sim_harness.streams import trial_key

    seed = int(run.name.rsplit("-", 1)[1])
    rows = []
    for path in sorted(glob.glob(str(run / "trials" / "*.json"))):
        body = json.loads(Path(path).read_text())
        meta = body["meta"]
        if "antipodal" not in meta:
            continue
        trial = trial_to_domain(read_trial(path))
        grasps = AntipodalSampler().sample(trial.points, np.random.default_rng([seed, trial_key(body["trial_id"])]))
        if not len(grasps) or len(grasps) != meta["antipodal"]["grasps"]:
            continue
        screw = PlanParams(screw=body["plan"]["screw"], env_contacts=body["plan"]["env_contacts"])
        task, opts = plan_params_to_domain(screw)  # the contacts do not depend on the task or load
        found = {
            c.index: c
            for c in score_grasps(trial.points, task, grasps.T_base_tcp, opts, openings=grasps.openings).candidates
        }
        for arm in ARMS:
            i = meta["antipodal"][arm]["executed"]
            if i is None or i not in found or not np.isfinite(found[i].contacts).all():
                continue
            T = grasps.T_base_tcp[i]
            offset = float((found[i].contacts.mean(axis=0) - T[:3, 3]) @ T[:3, 1])
            outcome = meta[f"{arm}_outcome"]
            rows.append({
                "trial": body["trial_id"], "task": body["task"], "arm": arm, "offset_mm": offset * 1e3,
                "width_mm": found[i].width * 1e3, "success": bool(outcome["success"]), "stage": outcome["stage"],
                "reason": outcome["reason"],
            })  # fmt: skip
    return rows


def bands(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows counted per band of ``|offset_mm|`` (:data:`BANDS_MM`)."""
    edges = (*BANDS_MM, float("inf"))
    out = []
    for lo, hi in itertools.pairwise(edges):
        sel = [r for r in rows if lo <= abs(r["offset_mm"]) < hi]
        failed = [r for r in sel if not r["success"]]
        out.append({
            "from_mm": lo, "to_mm": hi, "executed": len(sel), "failed": len(failed),
            "at_grasp": sum(1 for r in failed if r["stage"] == "grasp"),
        })  # fmt: skip
    return out


def main() -> None:
    """Count and print."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = [r for run in args.runs for r in offsets(run)]
    table = bands(rows)
    if args.json:
        print(json.dumps({"bands": table, "grasps": rows}, indent=1))
        return
    print(f"{len(rows)} executed grasps of {', '.join(ARMS)}")
    for b in table:
        print(
            f"|offset| {b['from_mm']:.0f}-{b['to_mm']:.0f} mm: {b['executed']} executed, {b['failed']} failed, "
            f"{b['at_grasp']} of them at the grasp (the fingers not both touching)"
        )
    for r in rows:
        if not r["success"] and r["stage"] == "grasp":
            print(
                f"  {r['trial']} {r['arm']}: offset {r['offset_mm']:+.1f} mm, "
                f"contacts {r['width_mm']:.1f} mm apart: {r['reason']}"
            )


if __name__ == "__main__":
    main()
