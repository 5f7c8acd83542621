"""Collisions of the Panda's links with other bodies (the table, the object), by closest points.

:class:`PandaCollisions` adds :meth:`~PandaCollisions.collisions` to the joints of
:class:`~sim_harness.joints.PandaJoints`; the motions of :mod:`sim_harness.trajectories` check it
on the way, and :func:`sim_harness.execute.feasible` checks configurations statically.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass

import pybullet as p

from sim_harness.joints import PandaJoints


@dataclass(frozen=True)
class Contact:
    """A robot link touching (or within the margin of) another body.

    Attributes:
        body: PyBullet id of the other body.
        robot_link: Link index on the robot (-1 is the base).
        distance: Signed distance, metres (negative: penetration).
    """

    body: int
    robot_link: int
    distance: float


class PandaCollisions(PandaJoints):
    """Which of the Panda's links are within a margin of which bodies."""

    def collisions(
        self, bodies: Sequence[int], *, ignore_links: Collection[int] = (), margin: float = 0.0
    ) -> tuple[Contact, ...]:
        """Robot links (base excluded) within ``margin`` metres of any of ``bodies``.

        Uses ``p.getClosestPoints``; returns the closest contact of each (body, link) pair.

        Args:
            bodies: PyBullet ids of the bodies to check.
            ignore_links: Robot link indices not reported (e.g. the fingers when grasping).
            margin: Largest reported distance, metres (0: touching or penetrating only).
        """
        out: dict[tuple[int, int], Contact] = {}
        for body in bodies:
            points = p.getClosestPoints(self.body, body, margin, physicsClientId=self._cid)
            for point in points:
                link, distance = int(point[3]), float(point[8])
                if link < 0 or link in ignore_links:
                    continue
                key = (body, link)
                if key not in out or distance < out[key].distance:
                    out[key] = Contact(body, link, distance)
        return tuple(out.values())

    def default_collision_bodies(self) -> tuple[int, ...]:
        """The table and, if spawned, the object."""
        obj = self.scene.object_id
        return (self.scene.table_id,) if obj is None else (self.scene.table_id, obj)
