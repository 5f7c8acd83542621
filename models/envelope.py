"""The training envelope of a metric network: the boxes and screws its data drew.

A network ranks contact pairs well only on what it was trained on (issue #12: the v2 network,
trained on jaw sides from 20 mm, ranked a 12.7 mm domino box's grasps no better than chance).
The envelope is stated in every model card (``card["envelope"]``) and the planner checks each
request against it: outside it, the plan is scored by the exact SOCP and says so.

Frames are the data's {O} (:mod:`models.data.screws`): the cuboid centred at the origin, ``y``
between the fingers (the jaw side), ``x`` along the contact faces, ``z`` up. Every family's
screws are lines (pure rotations) in any direction; their axes pass within
``axis_distance_max`` of the box centre. The network never sees environment contacts: the only
ones in its data are a pivot's two edge ends on the support.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

#: Extra reach of a ``pour`` screw's axis above the top face in the data, metres (models.data.screws).
POUR_LIFT = 0.05
#: Half side of the cube a ``random`` screw's point is drawn from, metres (models.data.screws).
RANDOM_POINT_HALF = 0.1


@dataclass(frozen=True)
class TrainingEnvelope:
    """What a network's training data covered.

    Attributes:
        extents_low: Smallest box sides ``(x, y, z)`` of {O} in the data, metres (``y``: the jaw side).
        extents_high: Largest box sides, metres.
        axis_distance_max: The farthest any training screw's axis passed from the box centre, metres.
        screw_families: The screw families drawn (``pivot``, ``horizontal``, ``pour``, ...).
        env_contacts: ``pivot_edge_ends`` (the only environment contacts in the data), or ``none``.
    """

    extents_low: tuple[float, float, float]
    extents_high: tuple[float, float, float]
    axis_distance_max: float
    screw_families: tuple[str, ...]
    env_contacts: str = "pivot_edge_ends"

    @classmethod
    def from_box_ranges(
        cls, ranges: Iterable[tuple[ArrayLike, ArrayLike]], screw_families: Iterable[str]
    ) -> TrainingEnvelope:
        """The union of families' box ranges ``(low, high)`` and their screw families.

        The axis bound is the largest of the families' (models.data.screws): a ``random`` axis
        passes through a point of the cube ``[-0.1, 0.1]^3`` (at most ``0.1 sqrt 3`` away), a
        ``pour`` axis up to 5 cm above the top face of the tallest box, the others through the box.
        """
        lows, highs = zip(
            *((np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)) for lo, hi in ranges), strict=True
        )
        low, high = np.min(lows, axis=0), np.max(highs, axis=0)
        families = tuple(dict.fromkeys(screw_families))
        reach = [float(np.linalg.norm(0.5 * high))]  # a point inside the largest box
        if "pour" in families:
            reach.append(float(np.hypot(np.linalg.norm(0.5 * high[:2]), 0.5 * high[2] + POUR_LIFT)))
        if "random" in families:
            reach.append(float(np.sqrt(3.0) * RANDOM_POINT_HALF))
        return cls(
            (float(low[0]), float(low[1]), float(low[2])),
            (float(high[0]), float(high[1]), float(high[2])),
            max(reach),
            families,
            "pivot_edge_ends" if "pivot" in families else "none",
        )

    def to_dict(self) -> dict[str, Any]:
        """The card's ``envelope``."""
        return {
            "extents_low_m": list(self.extents_low),
            "extents_high_m": list(self.extents_high),
            "axis_distance_max_m": self.axis_distance_max,
            "screw_families": list(self.screw_families),
            "env_contacts": self.env_contacts,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> TrainingEnvelope:
        """Read a card's ``envelope``."""
        low, high = data["extents_low_m"], data["extents_high_m"]
        return cls(
            (float(low[0]), float(low[1]), float(low[2])),
            (float(high[0]), float(high[1]), float(high[2])),
            float(data["axis_distance_max_m"]),
            tuple(str(f) for f in data["screw_families"]),
            str(data.get("env_contacts", "pivot_edge_ends")),
        )

    def box_violations(self, extents: ArrayLike) -> list[str]:
        """Why a box of sides ``(x, y, z)`` in {O} (metres) is outside the envelope; empty if inside."""
        sides = np.asarray(extents, dtype=float)
        names = ("x (along the faces)", "y (the jaw side)", "z (up)")
        out = []
        for axis, name in enumerate(names):
            lo, hi = self.extents_low[axis], self.extents_high[axis]
            if not lo <= sides[axis] <= hi:
                out.append(
                    f"the box's {name} side is {1e3 * sides[axis]:.1f} mm, outside the training data's "
                    f"{1e3 * lo:.0f}-{1e3 * hi:.0f} mm"
                )
        return out

    def axis_violation(self, axis_distance: float) -> str | None:
        """Why a screw axis ``axis_distance`` metres from the box centre is outside, or ``None``."""
        if axis_distance <= self.axis_distance_max:
            return None
        return (
            f"the screw's axis passes {1e3 * axis_distance:.0f} mm from the box centre; the training "
            f"data's reach at most {1e3 * self.axis_distance_max:.0f} mm"
        )
