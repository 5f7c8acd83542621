"""Tasks whose load decides the grasp: heavy contents, a resisting torque, a push back (issue #14).

Each is one of :mod:`sim_harness.tasks`' tasks on a heavier object with a load the metric models
(:class:`~sim_harness.loads.ObjectLoad`), and the plan request says so (``load``: the whole
object's mass and centre of mass, the task's force and torque):

* ``pour_heavy``: the pour (lift 5 cm, 90 degrees about the long axis 2 cm above the top) of a
  container whose contents, :data:`POUR_MASS` kg in all, have run to one end: a point mass
  :data:`CONTENTS_OFFSET` of the long side from the centre towards a random end and
  :data:`CONTENTS_DROP` of the height below it. A grasp away from the centre of mass must hold
  the weight's moment about the closing axis with the pads' torsional friction alone.
* ``screw_resist``: the screw (lift 3 cm, 90 degrees about the vertical axis through the centre)
  against a resisting torque, :data:`RESIST_TORQUE` N m about the axis opposing the turn (a cap on
  a stiff thread), its contents placed as above (:data:`SCREW_MASS` kg in all).
* ``pivot_wall``: the pivot (30 degrees about the bottom edge nearer the robot) of a box whose top
  tips against a sprung wall: :data:`WALL_PUSH` N on the top centre, horizontal, against the top's
  motion (fixed to the box, as a plan's load is), its contents low at the centre
  (:data:`PIVOT_MASS` kg in all). The grasp must turn the box against the push with its lever about the edge.

The task wrench acts from the closing of the fingers to the end of the motion (``Scene.engaged_load``);
the contents from the placement on. The same load acts on ours and on both baselines; only our plan
is told of it (the baselines are task-agnostic), with the hand's contact model
(:func:`hand_contact`: the friction the simulation really has and the force the hand closes with).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, cast

import numpy as np

from screwmetric.geometry.obb import OrientedBox
from sim_harness.execute import GRASP_FORCE
from sim_harness.gripper import FINGER_FRICTION, pad_torsion_radius
from sim_harness.loads import ObjectLoad
from sim_harness.objects import ObjectSpec
from sim_harness.scene import TABLE_FRICTION
from sim_harness.tasks import Task, TaskName, make_task

LOADED_TASKS = ("pour_heavy", "screw_resist", "pivot_wall")
#: What the heavy pour's object weighs with its contents, kg (the contents make up the difference,
#: at least :data:`MIN_CONTENTS`): within the Panda's 3 kg payload, and light enough that the metric's
#: fingers (``f_max`` 30 N, mu 0.3) can still hold it somewhere.
POUR_MASS = 1.1
#: The resisted screw's object with its contents, kg.
SCREW_MASS = 1.0
#: The pivoted box with its contents (low at the centre), kg.
PIVOT_MASS = 1.2
#: The least contents any loaded object carries, kg.
MIN_CONTENTS = 0.2
#: How far the contents sit from the centre along the long footprint side, a fraction of that side
#: (0.5 is the end wall).
CONTENTS_OFFSET = 0.4
#: How far below the centre they sit, a fraction of the height.
CONTENTS_DROP = 0.3
#: The resisting torque of ``screw_resist``, N m.
RESIST_TORQUE = 0.4
#: The wall's push on the top of ``pivot_wall``, N.
WALL_PUSH = 4.0

_BASE_TASK = {"pour_heavy": "pour", "screw_resist": "screw", "pivot_wall": "pivot"}


#: The narrowest footprint a loaded object may have, metres: containers, which stand under their
#: contents (a 19 mm marker carrying a kilogram off its axis tips over; no one pours from it).
MIN_FOOTPRINT = 0.04


def eligible(spec: ObjectSpec, name: str) -> bool:
    """Whether loaded task ``name`` makes sense for an object (containers: boxes and cylinders tall enough)."""
    height = spec.extents[2]
    if spec.grasp_width < MIN_FOOTPRINT:
        return False
    if name == "pour_heavy":
        return spec.kind in ("box", "cylinder") and height >= 0.09
    if name == "screw_resist":
        return spec.kind in ("box", "cylinder") and height >= 0.06
    if name == "pivot_wall":
        return spec.kind == "box" and height >= 0.07
    return False


def contents_mass(name: str, body_mass: float) -> float:
    """What loaded task ``name``'s object carries on top of its own ``body_mass``, kg."""
    total = {"pour_heavy": POUR_MASS, "screw_resist": SCREW_MASS, "pivot_wall": PIVOT_MASS}[name]
    return max(total - body_mass, MIN_CONTENTS)


def hand_contact(spec: ObjectSpec) -> dict[str, float]:
    """The plan's ``contact``: the simulated hand and table as the metric should see them.

    The finger pads' and the table's coefficients are 1.0, and PyBullet multiplies a pair's
    coefficients, so both frictions are the object's own; the hand closes with
    :data:`~sim_harness.execute.GRASP_FORCE` newtons; the pads' torsion radius is
    :func:`~sim_harness.gripper.pad_torsion_radius`'s (0.011-0.013 m on the catalogue).
    """
    return {
        "mu": spec.lateral_friction * FINGER_FRICTION,
        "mu_env": spec.lateral_friction * TABLE_FRICTION,
        "e_r": pad_torsion_radius(spec.lateral_friction, spec.spinning_friction),
        "f_max": GRASP_FORCE,
    }


def loaded_task(name: str, box: OrientedBox, T_base_body: Any, end: int, body_mass: float) -> tuple[Task, ObjectLoad]:
    """Loaded task ``name`` on the object's true box, its body at ``T_base_body`` (4, 4).

    Args:
        name: One of :data:`LOADED_TASKS`.
        box: The gravity-aligned true box (:func:`~sim_harness.ground_truth.true_object_box`).
        T_base_body: The object's body pose (``Scene.object_pose``).
        end: +1 or -1: which end of the long side the contents have run to.
        body_mass: The object's own mass, kg.

    Returns:
        The task (built by :func:`~sim_harness.tasks.make_task` on ``box``) and the load.
    """
    task = replace(make_task(_BASE_TASK[name], box), name=cast(TaskName, name))
    long_axis, _, up = box.rotation.T
    T = np.asarray(T_base_body, dtype=np.float64)
    shifted = box.center + end * CONTENTS_OFFSET * box.extents[0] * long_axis - CONTENTS_DROP * box.extents[2] * up
    carried = contents_mass(name, body_mass)
    if name == "pour_heavy":
        return task, ObjectLoad.in_base(T, contents_mass=carried, contents_at=shifted)
    if name == "screw_resist":
        torque = -np.sign(task.angle) * RESIST_TORQUE * task.axis
        return task, ObjectLoad.in_base(T, contents_mass=carried, contents_at=shifted, torque=torque)
    low = box.center - CONTENTS_DROP * box.extents[2] * up
    top = box.center + up * box.extents[2] / 2
    edge_side = float(np.sign((task.point - box.center) @ long_axis))  # the top tips towards the edge
    push = -edge_side * WALL_PUSH * long_axis
    return task, ObjectLoad.in_base(T, contents_mass=carried, contents_at=low, force=push, force_at=top)
