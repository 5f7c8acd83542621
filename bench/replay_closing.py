"""Replay one executed study trial and show, for every closing of the gripper, what the hand touched.

    .venv/bin/python bench/replay_closing.py SEED TRIAL_ID [--arms A,B] [--objects-kind cylinder,urdf] [--json]

A trial's placement, capture and IK restarts come from its own streams (``sim_harness.streams``),
so one trial replays alone: this places the object as ``screwgrasp sim run --seed SEED`` does for
``TRIAL_ID`` (``{object}-{task}-{seed}-{index}``), runs the trial's arms (ours, the baselines, the
re-rank arms: ``--arms``) against a local service, and records each ``close_gripper`` call: the
outcome, then per physics step the finger positions, the normal force each robot link presses on
the object with, and the table's normal force on it (its weight when nothing presses it down).
Used to find why pads stalled on free-standing objects (docs/harness.md: the palm pressed the
object onto the table).
"""

from __future__ import annotations

import argparse
import json
import tempfile
from typing import Any

import numpy as np
import pybullet as p


def replay(seed: int, trial_id: str, arms: tuple[str, ...], kinds: tuple[str, ...]) -> list[dict[str, Any]]:
    """The closings of trial ``trial_id`` of a ``--seed seed`` study, in the order they ran."""
    from screwgrasp_client import GraspClient

    import sim_harness.gripper as gripper
    from screwgrasp.local_service import local_service
    from sim_harness.objects import get_object
    from sim_harness.robot import PandaRobot
    from sim_harness.scene import Scene
    from sim_harness.study import Study
    from sim_harness.study_config import StudyConfig

    name, task, _, _ = trial_id.rsplit("-", 3)
    closings: list[dict[str, Any]] = []
    close = gripper.PandaGripper.close_gripper

    def logged(self: gripper.PandaGripper, force: float = 40.0, *, timeout: float = 1.5) -> gripper.GripperResult:
        scene, steps = self.scene, []
        step = scene.step

        def traced(n: int = 1) -> None:
            step(n)
            obj, cid = scene.require_object(), self._cid
            links: dict[int, float] = {}
            for c in p.getContactPoints(bodyA=self.body, bodyB=obj, physicsClientId=cid):
                links[c[3]] = links.get(c[3], 0.0) + c[9]
            table = sum(c[9] for c in p.getContactPoints(bodyA=obj, bodyB=scene.table_id, physicsClientId=cid))
            steps.append({"fingers_mm": (self.finger_positions() * 1e3).round(2).tolist(), "links_N": links,
                          "table_N": round(table, 1)})  # fmt: skip

        scene.step = traced  # type: ignore[method-assign]
        try:
            result = close(self, force, timeout=timeout)
        finally:
            scene.step = step  # type: ignore[method-assign]
        closings.append({"width_mm": result.width * 1e3, "left": result.left_contact, "right": result.right_contact,
                         "palm": result.palm_contact, "steps": steps})  # fmt: skip
        return result

    gripper.PandaGripper.close_gripper = logged  # type: ignore[method-assign]
    config = StudyConfig(seed=seed, objects=0, screws=0, tasks=(task,), arms=arms, object_kinds=kinds)
    try:
        with tempfile.TemporaryDirectory(prefix="replay-closing-") as tmp, local_service(tmp) as (url, _), \
                GraspClient(url, timeout=60.0) as client, Scene() as scene:  # fmt: skip
            Study(client, tmp, config).executed_trial(scene, PandaRobot(scene), get_object(name), task, trial_id)
    finally:
        gripper.PandaGripper.close_gripper = close  # type: ignore[method-assign]
    return closings


def main() -> None:
    """Print each closing's outcome and forces (``--json``: every step)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("seed", type=int)
    parser.add_argument("trial_id")
    parser.add_argument("--arms", default="ours,antipodal,antipodal_scored")
    parser.add_argument("--objects-kind", default="cylinder,urdf")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    closings = replay(args.seed, args.trial_id, tuple(args.arms.split(",")), tuple(args.objects_kind.split(",")))
    if args.json:
        print(json.dumps(closings))
        return
    for k, c in enumerate(closings):
        last = c["steps"][-1] if c["steps"] else {}
        print(f"closing {k}: {c['width_mm']:.1f} mm, left {c['left']}, right {c['right']}, palm {c['palm']}")
        print(f"  at the end: links pressing the object (N) {last.get('links_N')}, table on it {last.get('table_N')} N")
        print(f"  mean table force {np.mean([s['table_N'] for s in c['steps']]):.1f} N over {len(c['steps'])} steps")


if __name__ == "__main__":
    main()
