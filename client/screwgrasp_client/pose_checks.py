"""What the service's poses step tried, and why it dropped the candidates it dropped."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

#: The counts of :class:`PoseChecks`, in their wire order.
POSE_CHECK_COUNTS = (
    "centres",
    "steep",
    "candidates",
    "too_wide",
    "too_deep",
    "below_support",
    "collides",
    "feasible",
    "returned",
)


@dataclass(frozen=True)
class PoseChecks:
    """What the service's poses step tried, and why it dropped the candidates it dropped.

    A candidate is a grasp centre with one approach face; a dropped one counts at the first check
    it fails, in the order ``too_wide``, ``too_deep``, ``below_support``, ``collides``, so
    ``candidates = too_wide + too_deep + below_support + collides + feasible``. An empty
    ``PlanResult.poses`` says why here.
    """

    #: Grasp centres tried: occupied cells above the region's cut (or region points).
    centres: int
    #: Of them, where the measured surface leans past the pads' friction cone (not tried).
    steep: int
    #: ``(centres - steep) x 3`` centre and approach pairs checked.
    candidates: int
    #: The opening needed past the measured surface exceeds the hand's.
    too_wide: int
    #: The fingers do not reach the grasp centre through that face.
    too_deep: int
    #: The hand would reach below the support plane.
    below_support: int
    #: The hand meets points of the object or of the scene's other objects.
    collides: int
    #: Passed every check.
    feasible: int
    #: Poses answered: ``min(feasible, max_poses)``.
    returned: int

    @classmethod
    def from_json(cls, body: dict[str, Any]) -> PoseChecks:
        """Parse a plan response's ``pose_checks`` (a count gRPC leaves out is 0)."""
        return cls(*(int(body.get(name, 0)) for name in POSE_CHECK_COUNTS))

    def summary(self) -> str:
        """One line: ``poses: 10 of 27 feasible (81 tried: 30 colliding, ...)``, and why no centre was tried."""
        dropped = [f"{getattr(self, name)} {words}" for name, words in _DROPPED.items() if getattr(self, name)]
        line = f"poses: {self.returned} of {self.feasible} feasible ({self.candidates} tried"
        line += (": " + ", ".join(dropped) + ")") if dropped else ")"
        if self.steep:
            line += f"; {self.steep} of {self.centres} grasp centres on a surface too steep for the pads"
        elif self.centres == 0:
            line += "; no occupied cell above the region's cut"
        return line


#: How :meth:`PoseChecks.summary` names each reason a candidate was dropped.
_DROPPED = {
    "too_wide": "too wide for the hand",
    "too_deep": "out of the fingers' reach",
    "below_support": "below the support",
    "collides": "colliding",
}
