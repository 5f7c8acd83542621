"""What a plan is for: one task screw or a sequence of segments, and the load the object carries.

Domain types of the request side (request frame); :mod:`service.planner.types` holds the options
and the results.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.pivot import EnvContact
from screwmetric.geometry.screw import Screw
from screwmetric.socp.problem import MetricParams

Array = NDArray[np.float64]


@dataclass(frozen=True)
class ScrewSegment:
    """One segment of a task: a turn about a screw (a task is a sequence of them).

    Attributes:
        screw: The screw in the request frame as it is at the start of the task: a later
            segment's screw is fixed to the object and moves with it through the earlier segments.
        angle: The turn about ``screw``, radians (right-handed about ``screw.l``; may be negative).
        env_contacts: Environment contacts during this segment, request frame, where they are at
            the segment's start (the world's: a table edge does not move with the object).
    """

    screw: Screw
    angle: float
    env_contacts: tuple[EnvContact, ...] = ()


#: What a plan is for: one task screw, or a sequence of segments.
Task = Screw | tuple[ScrewSegment, ...]


@dataclass(frozen=True)
class TaskLoad:
    """What the object weighs and what the world does to it during the task, request frame.

    Attributes:
        mass: Object mass, kilograms (>= 0).
        com: Centre of mass, metres, or ``None`` for the box centre.
        force: A force the world applies to the object during the task (contents that shift, a
            wall pushed against, a mechanism), newtons.
        point: Where ``force`` acts, metres, or ``None`` for the centre of mass.
        torque: A pure torque on the object (a screw cap that resists turning: ``-tau_r l``), N m.

    The load is fixed to the object: in a sequence it moves with it through the segments.
    """

    mass: float = 0.5
    com: tuple[float, float, float] | None = None
    force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    point: tuple[float, float, float] | None = None
    torque: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.mass) and self.mass >= 0.0):
            raise InvalidInputError(f"load.mass must be a finite number >= 0 kg, got {self.mass!r}", field="load")
        for name in ("com", "force", "point", "torque"):
            value = getattr(self, name)
            if value is not None and (len(value) != 3 or not np.all(np.isfinite(np.asarray(value, dtype=float)))):
                raise InvalidInputError(f"load.{name} must be 3 finite numbers, got {value!r}", field="load")

    def in_object(self, to_object: Array, box_center: Array, params: MetricParams) -> MetricParams:
        """``params`` with this load in the frame of ``to_object`` (``T_O,request``).

        ``com_O = T_O,req com`` (the box centre when not given); ``F_O = R F``; the moment about
        {O}'s origin ``tau_O = p_O x F_O + R tau`` with ``p_O = T_O,req point`` (the centre of
        mass when not given).
        """
        rot, shift = to_object[:3, :3], to_object[:3, 3]
        com = rot @ np.asarray(box_center if self.com is None else self.com, dtype=np.float64) + shift
        point = com if self.point is None else rot @ np.asarray(self.point, dtype=np.float64) + shift
        force = rot @ np.asarray(self.force, dtype=np.float64)
        torque = np.cross(point, force) + rot @ np.asarray(self.torque, dtype=np.float64)
        return params.with_updates(
            mass=float(self.mass),
            com=tuple(float(v) for v in com),
            external_force=tuple(float(v) for v in force),
            external_torque=tuple(float(v) for v in torque),
        )
