"""Synthetic trial files: boxes of household sizes on a table, each with a random task screw.

Sized like the trials of the 400-trial protocol (DESIGN.md section 10): one object, a few thousand
points, a random screw (direction uniform on the sphere, through a point within 0.1 m of the box
centre) or a pivot about a bottom edge with its two ends as environment contacts. Used by
``screwgrasp bench fge`` and by the worker's tests.
"""

from __future__ import annotations

import numpy as np

from screwmetric.geometry.synthetic import box_scene
from service.cloud_convert import cloud_to_wire
from service.schemas import EnvContactIn, PlanParams, ScrewIn
from service.worker.schemas import TrialIn

#: (name, extents x, y, z in metres): boxes the Panda can close on (y <= 0.07 m).
HOUSEHOLD_BOXES: tuple[tuple[str, tuple[float, float, float]], ...] = (
    ("cracker_box", (0.16, 0.06, 0.21)),
    ("sugar_box", (0.09, 0.045, 0.175)),
    ("pudding_box", (0.11, 0.035, 0.09)),
    ("gelatin_box", (0.085, 0.03, 0.07)),
    ("meat_can", (0.10, 0.055, 0.083)),
    ("mustard_bottle", (0.095, 0.055, 0.19)),
    ("tea_box", (0.13, 0.065, 0.075)),
    ("soap_bar", (0.09, 0.05, 0.04)),
)


def synthetic_trial(index: int, seed: int = 0, points: int = 3000, task: str = "random") -> TrialIn:
    """Trial ``index`` of a seeded synthetic set.

    Args:
        index: Trial number (selects the box, its yaw and the screw).
        seed: Seed of the set.
        points: Points in the cloud.
        task: ``random`` (a random screw, no environment contact) or ``pivot``.
    """
    rng = np.random.default_rng([seed, index])
    name, extents = HOUSEHOLD_BOXES[index % len(HOUSEHOLD_BOXES)]
    scene = box_scene(
        extents=extents,
        angle=float(rng.uniform(-np.pi, np.pi)),
        origin=(0.55 + rng.uniform(-0.05, 0.05), rng.uniform(-0.1, 0.1), 0.0),
        n=points,
        seed=int(rng.integers(1 << 31)),
        noise=0.001,
    )
    env: list[EnvContactIn] = []
    if task == "pivot":
        axis, point = scene.screw.l, scene.edge_mid
        env = [EnvContactIn(point=list(e.point), normal=list(e.normal)) for e in scene.env]
    elif task == "random":
        d = rng.normal(size=3)
        axis, point = d / np.linalg.norm(d), scene.center + rng.uniform(-0.1, 0.1, 3)
    else:
        raise ValueError(f"task must be 'random' or 'pivot', got {task!r}")
    plan = PlanParams(screw=ScrewIn(axis=[float(v) for v in axis], point=[float(v) for v in point]), env_contacts=env)
    return TrialIn(
        trial_id=f"{name}-{task}-{seed}-{index:04d}",
        object=name,
        task=task,
        seed=seed * 100003 + index,
        cloud=cloud_to_wire(scene.points),
        plan=plan,
    )
