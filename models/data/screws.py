"""Task screws on a cuboid in its object frame {O}, one function per family of DESIGN.md section 5.

The cuboid is centred at the origin of {O} with extents ``(dx, dy, dz)``, ``z`` up, standing on the
table at ``z = -dz/2``; the contact faces are ``+-y``. Environment contacts (pivots only) are the
two ends of the pivot edge with inward normal ``+z`` (the table pushes up).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.obb import OrientedBox
from screwmetric.geometry.pivot import pivot_edge
from screwmetric.geometry.screw import Screw, screw_from_axis_point

Array = NDArray[np.float64]

#: Families a v2 cuboid draws its screws from, in order (two pivots and two random lines).
V2_SCREW_FAMILIES = ("pivot", "pivot", "horizontal", "pour", "vertical", "long_axis", "random", "random")


class TaskScrew(NamedTuple):
    """A task screw with its environment contacts.

    Attributes:
        family: ``pivot``, ``horizontal``, ``pour``, ``vertical``, ``long_axis`` or ``random``.
        screw: The line in {O}.
        env_points: Shape (K, 3), metres (K = 2 for pivots, 0 otherwise).
        env_normals: Shape (K, 3).
    """

    family: str
    screw: Screw
    env_points: Array
    env_normals: Array


_NO_ENV = np.zeros((0, 3))


def pivot_screw(extents: Array, edge: int) -> TaskScrew:
    """Pivot about bottom edge ``edge`` of the cuboid (:func:`screwmetric.geometry.pivot.pivot_edge`).

    Edges are the vertical faces whose bottom edge turns: 0 at ``x = +dx/2`` and 1 at
    ``x = -dx/2`` (both along y, perpendicular to the contact faces: the paper's v1 pivot), 2 at
    ``y = +dy/2`` and 3 at ``y = -dy/2`` (along x). The screw passes through the edge's midpoint;
    its sign is the one that lifts the centre of mass, and the edge's two ends are the
    environment contacts.

    Raises:
        InvalidInputError: ``edge`` is not 0..3.
    """
    if edge not in range(4):
        raise InvalidInputError(f"pivot edge must be 0..3, got {edge}", field="edge")
    pivot = pivot_edge(OrientedBox(np.zeros(3), np.eye(3), np.asarray(extents, dtype=np.float64)), edge)
    return TaskScrew("pivot", pivot.screw, pivot.env_points, pivot.env_normals)


def _horizontal(rng: np.random.Generator) -> Array:
    angle = rng.uniform(0.0, 2.0 * np.pi)
    return np.array([np.cos(angle), np.sin(angle), 0.0])


def sample_screw(rng: np.random.Generator, extents: Array, family: str) -> TaskScrew:
    """Draw one task screw of ``family`` on a cuboid.

    Families (no environment contacts except ``pivot``):
        pivot: a random bottom edge of the four (:func:`pivot_screw`);
        horizontal: a horizontal axis through a uniform point of the box;
        pour: a horizontal axis through a point up to 5 cm above the top face;
        vertical: ``+-z`` through a uniform point of the footprint;
        long_axis: ``+-`` the box's longest axis through (near) the centre (screwing);
        random: a direction uniform on the sphere through a point of a 0.2 m cube.
    """
    half = 0.5 * extents
    if family == "pivot":
        return pivot_screw(extents, int(rng.integers(0, 4)))
    if family == "horizontal":
        direction, point = _horizontal(rng), rng.uniform(-half, half)
    elif family == "pour":
        point = np.array([*rng.uniform(-half[:2], half[:2]), half[2] + rng.uniform(0.0, 0.05)])
        direction = _horizontal(rng)
    elif family == "vertical":
        direction = np.array([0.0, 0.0, rng.choice([-1.0, 1.0])])
        point = np.array([*rng.uniform(-half[:2], half[:2]), 0.0])
    elif family == "long_axis":
        direction = np.eye(3)[int(np.argmax(extents))] * rng.choice([-1.0, 1.0])
        point = rng.normal(0.0, 0.005, 3)
    elif family == "random":
        d = rng.normal(size=3)
        direction, point = d / np.linalg.norm(d), rng.uniform(-0.1, 0.1, 3)
    else:
        raise InvalidInputError(f"unknown screw family {family!r}", field="family")
    return TaskScrew(family, screw_from_axis_point(direction, point), _NO_ENV, _NO_ENV)
