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

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

#: Extra reach of a ``pour`` screw's axis above the top face in the data, metres (models.data.screws).
POUR_LIFT = 0.05
#: Half side of the cube a ``random`` screw's point is drawn from, metres (models.data.screws).
RANDOM_POINT_HALF = 0.1
#: The friction draws' range stated in the envelope: this many standard deviations either side of
#: their mean (clipped at their floor): 4 sigma holds all but 6e-5 of the draws.
MU_SIGMAS = 4.0
#: The parameters the data held fixed (at :class:`~screwmetric.socp.problem.MetricParams`' defaults).
FIXED_PARAMETERS = ("mu_env", "e_r", "f_max", "mass", "gravity", "com")
#: The task load's parameters: zero in every label (the data generator never sets them).
UNLOADED = ("external_force", "external_torque")


def _same_value(value: Any, trained: float | tuple[float, ...], atol: float = 1e-9) -> bool:
    """Whether a parameter (a number or a short sequence) equals the trained one to ``atol``.

    Plain Python on a handful of floats: every plan checks six parameters, and ``np.allclose``
    costs tens of microseconds a call.
    """
    sequence = isinstance(value, (tuple, list)) or (isinstance(value, np.ndarray) and value.ndim > 0)
    given = tuple(float(v) for v in value) if sequence else (float(value),)
    expected = trained if isinstance(trained, tuple) else (trained,)
    return len(given) == len(expected) and all(abs(a - b) <= atol for a, b in zip(given, expected, strict=True))


@dataclass(frozen=True)
class TrainingEnvelope:
    """What a network's training data covered.

    Attributes:
        extents_low: Smallest box sides ``(x, y, z)`` of {O} in the data, metres (``y``: the jaw side).
        extents_high: Largest box sides, metres.
        axis_distance_max: The farthest any training screw's axis passed from the box centre, metres.
        screw_families: The screw families drawn (``pivot``, ``horizontal``, ``pour``, ...).
        env_contacts: ``pivot_edge_ends`` (the only environment contacts in the data), or ``none``.
        mu_range: The finger friction the labels were averaged over, ``(low, high)``
            (:data:`MU_SIGMAS` of the draws), or ``None`` where the card does not say.
        fixed_params: The other SOCP parameters, held at one value in all the data:
            ``((name, value), ...)`` with :data:`FIXED_PARAMETERS`' names (``gravity`` and ``com``
            in {O}); empty where the card does not say.
    """

    extents_low: tuple[float, float, float]
    extents_high: tuple[float, float, float]
    axis_distance_max: float
    screw_families: tuple[str, ...]
    env_contacts: str = "pivot_edge_ends"
    mu_range: tuple[float, float] | None = None
    fixed_params: tuple[tuple[str, float | tuple[float, ...]], ...] = ()

    @classmethod
    def from_box_ranges(
        cls,
        ranges: Iterable[tuple[ArrayLike, ArrayLike]],
        screw_families: Iterable[str],
        mu_range: tuple[float, float] | None = None,
        fixed_params: Mapping[str, float | tuple[float, ...]] | None = None,
    ) -> TrainingEnvelope:
        """The union of families' box ranges ``(low, high)`` and their screw families.

        ``mu_range`` and ``fixed_params`` are the parameters the labels were computed with.

        The axis bound is the largest of the families' (models.data.screws): a ``random`` axis
        passes through a point of the cube ``[-0.1, 0.1]^3`` (at most ``0.1 sqrt 3`` away), a
        ``pour`` axis up to 5 cm above the top face of the tallest box, the others through the box.
        """
        lows, highs = zip(
            *((np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)) for lo, hi in ranges), strict=True
        )
        low, high = np.min(lows, axis=0), np.max(highs, axis=0)
        families = tuple(dict.fromkeys(screw_families))
        # math.hypot, not np.linalg.norm: the same bits on every numpy (numpy 2.4's norm differs from
        # earlier ones in the last place, and the cards store the envelope exactly)
        half = [0.5 * float(v) for v in high]
        reach = [math.hypot(*half)]  # a point inside the largest box
        if "pour" in families:
            reach.append(math.hypot(math.hypot(half[0], half[1]), half[2] + POUR_LIFT))
        if "random" in families:
            reach.append(float(np.sqrt(3.0) * RANDOM_POINT_HALF))
        return cls(
            (float(low[0]), float(low[1]), float(low[2])),
            (float(high[0]), float(high[1]), float(high[2])),
            max(reach),
            families,
            "pivot_edge_ends" if "pivot" in families else "none",
            mu_range,
            tuple((name, fixed_params[name]) for name in FIXED_PARAMETERS if name in fixed_params)
            if fixed_params
            else (),
        )

    def to_dict(self) -> dict[str, Any]:
        """The card's ``envelope``."""
        return {
            "extents_low_m": list(self.extents_low),
            "extents_high_m": list(self.extents_high),
            "axis_distance_max_m": self.axis_distance_max,
            "screw_families": list(self.screw_families),
            "env_contacts": self.env_contacts,
            "mu_range": None if self.mu_range is None else list(self.mu_range),
            "fixed_params": {name: list(v) if isinstance(v, tuple) else v for name, v in self.fixed_params},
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
            None if data.get("mu_range") is None else (float(data["mu_range"][0]), float(data["mu_range"][1])),
            tuple(
                (name, tuple(float(x) for x in v) if isinstance(v, list) else float(v))
                for name, v in (data.get("fixed_params") or {}).items()
            ),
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

    def parameter_violations(self, params: Mapping[str, Any]) -> list[str]:
        """Why a plan's SOCP parameters (``MetricParams`` as a mapping of its fields) lie outside.

        The friction must fall in :attr:`mu_range`; every parameter the data held fixed must be
        that value (to 1e-9); a task load (:data:`UNLOADED`) must be zero, as in all the data. A
        card that states no friction range or fixed parameters checks only the load.
        """
        out = []
        if self.mu_range is not None and not self.mu_range[0] <= float(params["mu"]) <= self.mu_range[1]:
            out.append(
                f"the finger friction mu = {float(params['mu']):.3f} is outside the training data's "
                f"{self.mu_range[0]:.2f}-{self.mu_range[1]:.2f}"
            )
        for name in UNLOADED:  # every label was computed with no task load
            if name in params and np.any(np.asarray(params[name], dtype=float) != 0.0):
                value = np.asarray(params[name], dtype=float).tolist()
                out.append(f"{name} = {value}: the training data had no external load")
        for name, trained in self.fixed_params:
            if not _same_value(params[name], trained):
                shown = list(trained) if isinstance(trained, tuple) else trained
                value = np.asarray(params[name], dtype=float).tolist()
                out.append(f"{name} = {value} differs from the training data's {shown} (the network saw only that)")
        return out

    def axis_violation(self, axis_distance: float) -> str | None:
        """Why a screw axis ``axis_distance`` metres from the box centre is outside, or ``None``."""
        if axis_distance <= self.axis_distance_max:
            return None
        return (
            f"the screw's axis passes {1e3 * axis_distance:.0f} mm from the box centre; the training "
            f"data's reach at most {1e3 * self.axis_distance_max:.0f} mm"
        )
