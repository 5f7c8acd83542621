"""The simulated Franka Panda's description: joint names, the TCP, the opening, home and motor limits.

The harness's one definition of these numbers (the robot modules, the task execution, the study
and the object catalogue read them here). The service models the same hand on its own
(``service/planner/gripper.py``, which the harness may not import); a test checks that a plan's
``gripper`` carries the same opening and TCP offset (tests/sim_harness/test_panda.py).

Frames (base frame = world frame, z up, metres):

* ``panda_hand`` (the flange link) has ``z`` out of the flange and the fingers sliding along its
  ``y`` axis (``panda_finger_joint1`` along +y, ``panda_finger_joint2`` along -y).
* The TCP frame has the hand's axes (``z`` = approach, ``y`` = closing direction, ``x = y x z``)
  and its origin :data:`TCP_OFFSET` = 0.1034 m along the hand's ``z``, between the fingertips:
  ``T_base,TCP = T_base,hand @ T_HAND_TCP``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

#: Names of the seven arm joints, base to flange.
ARM_JOINT_NAMES = tuple(f"panda_joint{i}" for i in range(1, 8))
#: Names of the two finger joints (prismatic, 0 to 0.04 m each).
FINGER_JOINT_NAMES = ("panda_finger_joint1", "panda_finger_joint2")
#: The flange link whose pose IK targets.
HAND_LINK_NAME = "panda_hand"
#: Flange to TCP along the hand's z axis, metres.
TCP_OFFSET = 0.1034
#: ``T_hand,TCP``: a pure translation of TCP_OFFSET along z, shape (4, 4).
T_HAND_TCP: NDArray[np.float64] = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, TCP_OFFSET], [0.0, 0.0, 0.0, 1.0]]
)
#: The hand turned half a turn about the TCP's z (the approach), shape (4, 4): the Panda's two
#: fingers are alike, so ``T_base_tcp @ T_TCP_TWIN`` is the same grasp (the same contacts, the
#: fingers swapped) with the wrist turned 180 degrees, which joint 7's range may reach where the
#: pose itself is not.
T_TCP_TWIN: NDArray[np.float64] = np.diag([-1.0, -1.0, 1.0, 1.0])
#: Largest finger opening (distance between the finger joints, 2 x 0.04 m of stroke), metres.
MAX_OPENING = 0.08
#: Room the open fingers leave around an object before closing, both sides together, metres.
OPENING_CLEARANCE = 0.01
#: Home configuration, radians: hand pointing down above the table, TCP at about (0.31, 0, 0.49).
HOME_Q = (0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4)
#: Joint torque limits of the arm motors, N m (Franka datasheet).
ARM_FORCES = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
#: Default squeezing force of each finger motor, newtons.
FINGER_FORCE = 40.0
#: Finger speed when opening and closing, m/s per finger.
FINGER_SPEED = 0.1
