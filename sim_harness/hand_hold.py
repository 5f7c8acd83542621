"""How much torque the simulated hand holds about its axes, against the metric's soft fingers.

:func:`held_torque` takes a box from above at its centre (the closing axis along the box's short
horizontal side, the TCP 2.5 cm below the top), closes with a force, lifts it 5 cm, then ramps a
pure torque on the box (:data:`RAMP_STEP` every :data:`RAMP_HOLD` physics steps) about one axis of
the hand until the box turns more than :data:`SLIP_DEG` in the hand. Two axes:

* ``closing`` (the hand's y, the pads' normal): against the pads' torsion alone. The metric's soft
  finger holds ``|tau_i| <= mu e_r f_i`` (DESIGN.md section 4): two fingers squeezing with ``F``
  hold ``2 mu e_r F``, with the pads' :func:`~sim_harness.gripper.pad_torsion_radius`.
* ``approach`` (the hand's z): against the jaws' couple, each pad's friction ``mu F`` at half the
  grasp width ``w`` from the axis: ``mu F w``.

A box's weight acts through the grasp centre, so gravity adds no torque about either axis. This
measures the harness's hand (what the loaded tasks' grasps can hold); nothing here is the service's.
``bench/hand_torsion.py`` prints it for a few objects and forces.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from sim_harness.execute import in_hand
from sim_harness.gripper import FINGER_FRICTION, pad_torsion_radius
from sim_harness.loads import ObjectLoad
from sim_harness.motion import rotation_angle
from sim_harness.objects import get_object
from sim_harness.robot import PandaRobot
from sim_harness.scene import Scene

HandAxis = Literal["closing", "approach"]
#: TCP axes of a top-down grasp closing along the base's y: x along +x, y along -y, z down.
DOWN = np.diag([1.0, -1.0, -1.0])
#: Torque added every ramp step, N m.
RAMP_STEP = 0.02
#: Physics steps between ramp steps (0.1 s at 240 Hz).
RAMP_HOLD = 24
#: The ramp stops here, N m (a hand that holds this much holds any load of the harness's tasks).
TORQUE_CAP = 5.0
#: The box has slipped when it has turned this far in the hand, degrees.
SLIP_DEG = 2.0
#: Where the box stands, base frame, metres.
AT = (0.55, 0.0)


@dataclass(frozen=True)
class HeldTorque:
    """What the hand held about one of its axes.

    Attributes:
        object: The catalogue name.
        force: Each finger's force limit, newtons.
        axis: ``closing`` or ``approach``.
        mu: The pads' friction on the object (the pads' coefficient times the object's).
        width: The grasp width the fingers closed to, metres.
        held: The last torque before the box turned :data:`SLIP_DEG` in the hand, N m
            (:data:`TORQUE_CAP` if it never did).
        metric: What the metric's fingers hold about that axis, N m: ``2 mu e_r F`` (closing) or
            ``mu F w`` (approach).
    """

    object: str
    force: float
    axis: HandAxis
    mu: float
    width: float
    held: float
    metric: float


def held_torque(scene: Scene, robot: PandaRobot, name: str, force: float, axis: HandAxis) -> HeldTorque:
    """Grasp box ``name`` from above with ``force`` N a finger, lift it, ramp a torque about ``axis``."""
    spec = get_object(name)
    body = scene.spawn(spec, AT)
    robot.reset_home()
    top = float(scene.object_aabb()[1][2])
    grasp = np.eye(4)
    grasp[:3, :3], grasp[:3, 3] = DOWN, [AT[0], AT[1], top - 0.025]
    pregrasp = grasp.copy()
    pregrasp[2, 3] += 0.10
    robot.open_gripper()
    robot.move_to_pose(pregrasp)
    robot.move_linear(grasp)
    width = robot.close_gripper(force).width
    lifted = robot.tcp_pose()
    lifted[2, 3] += 0.05
    robot.move_linear(lifted, max_velocity=0.2)
    robot.hold(60)
    held_at = in_hand(robot, scene)
    # the hand's axis in the box's body frame {B}: the load's torque turns with the box
    in_body = scene.object_pose()[:3, :3].T @ DOWN[:, 1 if axis == "closing" else 2]
    torque, held = 0.0, TORQUE_CAP
    with scene.engaged_load():
        while torque < TORQUE_CAP:
            torque += RAMP_STEP
            tx, ty, tz = (float(v) for v in torque * in_body)
            scene.object_load = ObjectLoad(torque=(tx, ty, tz))
            scene.step(RAMP_HOLD)
            turned = math.degrees(rotation_angle(held_at[:3, :3], in_hand(robot, scene)[:3, :3]))
            if turned > SLIP_DEG or not all(robot.finger_contacts(body)):
                held = torque - RAMP_STEP
                break
    scene.object_load = None
    mu = spec.lateral_friction * FINGER_FRICTION
    e_r = pad_torsion_radius(spec.lateral_friction, spec.spinning_friction)
    metric = 2.0 * mu * e_r * force if axis == "closing" else mu * force * width
    return HeldTorque(name, force, axis, mu, width, held, metric)
