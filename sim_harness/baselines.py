"""The task-agnostic baselines: which of the service's poses a planner that ignores the task would try.

Both draw on the same wide plan (threshold 0.001, up to 200 poses: nearly every grasp the service
finds on the cloud, whatever the task) and return an order of its poses; the study executes the
first one that :func:`~sim_harness.execute.feasible` passes, as for ours.

* ``centre``: nearest the box centre first (the grasp a "grasp it in the middle" heuristic takes).
* ``top_down``: the grasp a generic top-down grasp generator picks: an approach within
  :data:`TOP_DOWN_CONE_DEG` of straight down, nearest the box's vertical centre line, with the
  finger contacts :data:`TOP_DOWN_DEPTH` below the top (fingertips well over the top edge, as a
  parallel-jaw generator trained on table-top picks places them), the most vertical first among
  equals. Poses outside the cone follow,
  most vertical first, so a box that cannot be grasped from above still gets a try.

The boxes are the service's (``plan.box_*``, what a generator sees on the cloud), not the truth.
"""

from __future__ import annotations

import numpy as np
from screwgrasp_client import PlanResult

from screwmetric.errors import InvalidInputError

BASELINES = ("centre", "top_down")
#: Largest angle between a top-down grasp's approach and straight down, degrees.
TOP_DOWN_CONE_DEG = 25.0
#: How far below the box top a top-down grasp's contacts sit, metres.
TOP_DOWN_DEPTH = 0.02
#: Horizontal distances within this are a tie (decided by the depth), metres.
TIE = 0.005


def centre_order(plan: PlanResult) -> list[int]:
    """Indices of ``plan.poses``, nearest the box centre first (stable)."""
    dist = [float(np.linalg.norm(p.position - plan.box_center)) for p in plan.poses]
    return [int(i) for i in np.argsort(dist, kind="stable")]


def top_down_order(plan: PlanResult) -> list[int]:
    """Indices of ``plan.poses`` in a top-down generator's order (see the module docstring)."""
    down = np.array([0.0, 0.0, -1.0])
    top = float(plan.box_center[2] + np.abs(plan.box_rotation[2]) @ plan.box_extents / 2)
    inside: list[tuple[float, float, float, int]] = []
    outside: list[tuple[float, int]] = []
    for i, pose in enumerate(plan.poses):
        angle = float(np.degrees(np.arccos(np.clip(pose.approach @ down, -1.0, 1.0))))
        if angle <= TOP_DOWN_CONE_DEG:
            centre = pose.contacts.mean(axis=0)
            horizontal = float(np.linalg.norm(centre[:2] - plan.box_center[:2]))
            inside.append((round(horizontal / TIE), abs(float(centre[2]) - (top - TOP_DOWN_DEPTH)), angle, i))
        else:
            outside.append((angle, i))
    return [i for *_, i in sorted(inside)] + [i for _, i in sorted(outside)]


def baseline_order(name: str, plan: PlanResult) -> list[int]:
    """The order of baseline ``name`` (one of :data:`BASELINES`)."""
    if name == "centre":
        return centre_order(plan)
    if name == "top_down":
        return top_down_order(plan)
    raise InvalidInputError(f"unknown baseline {name!r}; use one of {', '.join(BASELINES)}", field="baselines")
