"""How much torque the simulated Panda hand holds, against what the metric's soft fingers hold.

    .venv/bin/python bench/hand_torsion.py [--objects wooden_block,cracker_box,sugar_box] [--forces 20,30,40] [--json]

For each object, finger force and hand axis, :func:`sim_harness.hand_hold.held_torque` (its
docstring says how): the torque held before the box turned 2 degrees in the hand, the metric's
(``2 mu e_r F`` about the closing axis, ``mu F w`` about the approach), and the torsion radius the
pads behave as, ``held / (2 mu F)``. docs/harness.md quotes it.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict

from sim_harness.hand_hold import held_torque
from sim_harness.robot import PandaRobot
from sim_harness.scene import Scene


def main() -> None:
    """Measure and print the table (or ``--json``)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--objects", default="wooden_block,cracker_box,sugar_box")
    parser.add_argument("--forces", default="20,30,40")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = []
    with Scene() as scene:
        robot = PandaRobot(scene)
        for name in args.objects.split(","):
            for force in (float(f) for f in args.forces.split(",")):
                rows += [held_torque(scene, robot, name, force, axis) for axis in ("closing", "approach")]
    if args.json:
        print(json.dumps([asdict(r) for r in rows]))
        return
    print("| object | F (N) | axis | mu | held (N m) | the metric's (N m) | held / metric | held / (2 mu F) (m) |")
    print("| --- | ---: | --- | ---: | ---: | ---: | ---: | ---: |")
    for r in rows:
        radius = f"{r.held / (2 * r.mu * r.force):.4f}" if r.axis == "closing" else ""
        print(
            f"| {r.object} | {r.force:.0f} | {r.axis} | {r.mu:.2f} | {r.held:.2f} | {r.metric:.2f} "
            f"| {r.held / r.metric:.2f} | {radius} |"
        )


if __name__ == "__main__":
    main()
