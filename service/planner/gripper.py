"""Parallel-jaw grippers as data, and a box model of the hand for collision checks.

The TCP frame (DESIGN.md section 3): ``z`` = approach (into the object), ``y`` = closing
direction, ``x = y x z``, origin midway between the fingertips. In that frame the hand is three
boxes: the palm behind the fingers and two fingers at ``+-(opening/2 + thickness/2)`` along y.

Franka Hand (Panda) dimensions, from Franka's hand datasheet and the ``franka_description``
model: stroke 2 x 40 mm (0.08 m maximum opening); flange to TCP 0.1034 m; the housing's lowest
face, between and beside the fingers, 0.066 m from the flange (``franka_description``'s hand
meshes, visual and collision, and the finger knuckles of NVlabs' ACRONYM / GraspGen Franka
gripper model, at z = 0.066 in the hand frame), 37.4 mm behind the TCP. The model's palm starts
1.4 mm lower, 0.0674 m out, so the fingers reach 0.036 m in front of it (about the margin a
physics engine keeps about the hull: the simulated hand touches 36.5 mm behind the TCP). The
finger joints' origin, 0.0584 m out, lies inside the housing: it is not the palm's face. It was
taken for it until 2026-12-22, which let a grasp put the palm up to 7.6 mm into an object's top
(docs/planner.md). Fingertips about 0.009 m past the TCP; palm about 0.205 m long (along the
closing axis), 0.063 m deep and 0.0674 m tall; fingers about 0.021 m wide and 0.012 m thick. The
boxes are slightly larger than the metal so that the checks are conservative.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from screwmetric.errors import InvalidInputError

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Gripper:
    """A parallel-jaw gripper (lengths in metres).

    Attributes:
        name: Name reported in responses.
        max_opening: Largest distance between the fingers' inner faces.
        finger_depth: How far the fingers reach in front of the palm (palm face to TCP).
        finger_tip: How far the fingertips extend past the TCP.
        finger_width: Finger size along the TCP's x axis.
        finger_thickness: Finger size along the closing axis (y).
        palm_length: Palm size along the closing axis (y).
        palm_width: Palm size along x.
        palm_height: Palm size along the approach axis (flange to palm face).
        tcp_offset: Flange to TCP along the approach axis.
        clearance: Opening beyond the object's width before closing, per side.
    """

    name: str = "franka_panda_hand"
    max_opening: float = 0.08
    finger_depth: float = 0.036
    finger_tip: float = 0.009
    finger_width: float = 0.022
    finger_thickness: float = 0.013
    palm_length: float = 0.21
    palm_width: float = 0.065
    palm_height: float = 0.0674
    tcp_offset: float = 0.1034
    clearance: float = 0.005

    def __post_init__(self) -> None:
        for key, value in asdict(self).items():
            if key != "name" and not (np.isfinite(value) and value > 0):
                raise InvalidInputError(
                    f"gripper.{key} must be a positive length, got {value!r}", field=f"gripper.{key}"
                )

    def opening_for(self, width: float) -> float:
        """Pre-grasp opening for an object ``width`` wide: width plus clearance, capped at the maximum."""
        return float(min(self.max_opening, width + 2.0 * self.clearance))

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (the ``gripper`` of a plan response), with the TCP definition."""
        return {
            **asdict(self),
            "tcp": "z = approach (into the object), y = closing direction, x = y x z; "
            "origin midway between the fingertips",
        }


#: The Franka Emika Panda hand, the default.
PANDA = Gripper()


class HandBox(NamedTuple):
    """An axis-aligned box in the TCP frame: ``lo`` and ``hi`` corners, shape (3,) each."""

    name: str
    lo: Array
    hi: Array


def hand_bounds(gripper: Gripper, openings: Array) -> tuple[Array, Array]:
    """The palm and the two fingers as boxes in the TCP frame, for each of ``openings``.

    Args:
        gripper: The hand.
        openings: Distances between the fingers' inner faces, shape (K,), metres.

    Returns:
        ``(lo, hi)``: the boxes' corners, shape (K, 3, 3) each: box 0 the palm, 1 the left
        finger (``+y``), 2 the right finger (``-y``); the last axis x, y, z.
    """
    g = gripper
    half = 0.5 * np.asarray(openings, dtype=np.float64)
    k = half.shape[0]
    lo, hi = np.empty((k, 3, 3)), np.empty((k, 3, 3))
    lo[:, 0] = (-g.palm_width / 2, -g.palm_length / 2, -g.finger_depth - g.palm_height)
    hi[:, 0] = (g.palm_width / 2, g.palm_length / 2, -g.finger_depth)
    lo[:, 1:, 0], hi[:, 1:, 0] = -g.finger_width / 2, g.finger_width / 2
    lo[:, 1:, 2], hi[:, 1:, 2] = -g.finger_depth, g.finger_tip
    lo[:, 1, 1], hi[:, 1, 1] = half, half + g.finger_thickness
    lo[:, 2, 1], hi[:, 2, 1] = -half - g.finger_thickness, -half
    return lo, hi


def hand_boxes(gripper: Gripper, opening: float) -> list[HandBox]:
    """The palm and the two fingers as boxes in the TCP frame, fingers ``opening`` apart (:func:`hand_bounds`)."""
    lo, hi = hand_bounds(gripper, np.array([opening]))
    return [HandBox(name, lo[0, b], hi[0, b]) for b, name in enumerate(("palm", "finger_left", "finger_right"))]


def box_corners(box: HandBox) -> Array:
    """The 8 corners of a hand box in the TCP frame, shape (8, 3)."""
    idx = np.arange(8)
    pick = np.stack([(idx >> k) & 1 for k in range(3)], axis=1).astype(bool)
    return np.where(pick, box.hi, box.lo)


def points_in_hand(points_tcp: Array, boxes: list[HandBox], margin: float = 0.0) -> NDArray[np.bool_]:
    """Which points (TCP frame, shape (N, 3)) lie inside any hand box grown by ``margin``, shape (N,)."""
    inside = np.zeros(points_tcp.shape[0], dtype=bool)
    for box in boxes:
        inside |= np.all((points_tcp >= box.lo - margin) & (points_tcp <= box.hi + margin), axis=1)
    return inside
