"""The Panda hand: finger friction, the coupled fingers, opening, closing with a force limit, contacts.

:class:`PandaGripper` sets the finger pads' friction and the gear constraint that couples the two
fingers (equal travel, as the hand's single rack does) when the robot is built, and adds
:meth:`~PandaGripper.open_gripper`, :meth:`~PandaGripper.close_gripper` and
:meth:`~PandaGripper.finger_contacts` to the joints of :class:`~sim_harness.joints.PandaJoints`.
The finger motors keep their last command, so a closed gripper keeps squeezing while the arm
moves. The opening and the default force: :mod:`sim_harness.panda`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

from screwmetric.errors import InvalidInputError
from sim_harness.joints import PandaJoints
from sim_harness.panda import FINGER_FORCE, MAX_OPENING
from sim_harness.scene import Scene

#: Lateral friction of the finger pads (PyBullet multiplies it with the object's coefficient).
FINGER_FRICTION = 1.0
#: Spinning (torsional) friction of the finger pads, metres: the metric's soft-finger torsion
#: radius ``e_r`` (DESIGN.md section 4). Bullet does not multiply spinning coefficients: a contact's
#: is ``s_a mu_b + s_b mu_a`` (``btManifoldResult::calculateCombinedSpinningFriction``, clamped to
#: 10), and a pad resists a torsion up to that times its normal force. See
#: :func:`pad_torsion_radius`. (It was 1.0 until 2026-12-21, which made the pads hold about 50 times the
#: metric's torsion: docs/harness.md.)
FINGER_SPINNING_FRICTION = 0.01
#: Largest force of the constraint that couples the two fingers, newtons.
FINGER_GEAR_FORCE = 100.0


def pad_torsion_radius(lateral_friction: float, spinning_friction: float) -> float:
    """The soft-finger torsion radius ``e_r`` the simulated pads have on an object, metres.

    Bullet combines a contact's friction as ``mu = mu_pad mu_obj`` and its spinning friction as
    ``s = s_pad mu_obj + s_obj mu_pad``, and holds ``|tau| <= s f`` about the normal; the metric's
    soft finger holds ``|tau| <= mu e_r f``, so ``e_r = s / mu``.

    Args:
        lateral_friction: The object's lateral friction coefficient.
        spinning_friction: The object's spinning friction, metres.
    """
    mu = FINGER_FRICTION * lateral_friction
    s = min(FINGER_SPINNING_FRICTION * lateral_friction + spinning_friction * FINGER_FRICTION, 10.0)
    return s / mu


@dataclass(frozen=True)
class GripperResult:
    """The outcome of closing the gripper.

    Attributes:
        width: Final distance between the finger joints (sum of both), metres.
        contact: Both fingers touch the object.
        left_contact: ``panda_leftfinger`` touches the object.
        right_contact: ``panda_rightfinger`` touches the object.
        steps: Physics steps taken.
        palm_contact: ``panda_hand`` (the palm) touches the object: the grasp was deeper than the
            fingers are long, and the palm pins the object against what it stands on.
    """

    width: float
    contact: bool
    left_contact: bool
    right_contact: bool
    steps: int
    palm_contact: bool


class PandaGripper(PandaJoints):
    """The Panda's two fingers as one parallel-jaw gripper."""

    def __init__(self, scene: Scene) -> None:
        """Look the joints up (:class:`PandaJoints`), set the pads' friction and couple the fingers."""
        super().__init__(scene)
        for link in self.finger_links:
            p.changeDynamics(
                self.body,
                link,
                lateralFriction=FINGER_FRICTION,
                spinningFriction=FINGER_SPINNING_FRICTION,
                physicsClientId=self._cid,
            )
        # The real hand drives both fingers through one rack: a gear constraint keeps q1 = q2, so
        # a sideways load (gravity when the hand is tilted) cannot push both fingers one way.
        self._finger_gear = p.createConstraint(
            self.body,
            self.finger_joints[0],
            self.body,
            self.finger_joints[1],
            jointType=p.JOINT_GEAR,
            jointAxis=[1.0, 0.0, 0.0],
            parentFramePosition=[0.0, 0.0, 0.0],
            childFramePosition=[0.0, 0.0, 0.0],
            physicsClientId=self._cid,
        )
        p.changeConstraint(
            self._finger_gear, gearRatio=-1.0, erp=0.1, maxForce=FINGER_GEAR_FORCE, physicsClientId=self._cid
        )

    def open_gripper(self, width: float = MAX_OPENING, *, timeout: float = 1.0) -> float:
        """Open (or close without force) the fingers to ``width`` metres; returns the reached width."""
        half = 0.5 * min(max(width, 0.0), MAX_OPENING)
        self._command_fingers(half, self._finger_force)
        for _ in range(math.ceil(timeout / self.scene.time_step)):
            self.scene.step(1)
            if float(np.abs(self.finger_positions() - half).max()) < 5e-4:
                break
        return self.finger_width()

    def close_gripper(self, force: float = FINGER_FORCE, *, timeout: float = 1.5) -> GripperResult:
        """Close both fingers with ``force`` newtons each until they stop; they keep squeezing.

        Args:
            force: Force limit of each finger motor, newtons.
            timeout: Simulated seconds allowed, seconds.

        Returns:
            The final width and which fingers touch the spawned object.
        """
        if force <= 0:
            raise InvalidInputError(f"force must be positive, got {force}", field="force")
        self._finger_force = force
        self._command_fingers(0.0, force)
        still = 0
        steps = 0
        previous = self.finger_positions()
        for k in range(1, math.ceil(timeout / self.scene.time_step) + 1):
            self.scene.step(1)
            steps = k
            now = self.finger_positions()
            moving = float(np.abs(now - previous).max()) > 2e-6
            previous = now
            still = 0 if moving else still + 1
            if k > 20 and (still >= 10 or now.sum() < 1e-4):
                break
        left, right = self.finger_contacts()
        return GripperResult(self.finger_width(), left and right, left, right, steps, self.palm_contact())

    def palm_contact(self, body: int | None = None) -> bool:
        """Whether the palm (``panda_hand``) touches ``body`` (default: the spawned object)."""
        return self._touches(self.hand_link, body)

    def finger_contacts(self, body: int | None = None) -> tuple[bool, bool]:
        """Whether the left and right finger touch ``body`` (default: the spawned object)."""
        left, right = (self._touches(link, body) for link in self.finger_links)
        return (left, right)

    def _touches(self, link: int, body: int | None) -> bool:
        """Whether the hand's ``link`` touches ``body`` (default: the spawned object; none: False)."""
        target = self.scene.object_id if body is None else body
        if target is None:
            return False
        return len(p.getContactPoints(self.body, target, linkIndexA=link, physicsClientId=self._cid)) > 0
