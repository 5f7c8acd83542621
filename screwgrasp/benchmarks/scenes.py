"""Synthetic scenes: a box standing on a table, sampled as a cloud, with its pivot task.

Used by ``screwgrasp bench plan`` and by the planner tests. The cloud covers every face but the
bottom (the table hides it), optionally with Gaussian noise.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from screwmetric.geometry.screw import Screw, screw_from_axis_point
from service.planner.types import EnvContact

Array = NDArray[np.float64]


class BoxScene(NamedTuple):
    """A box on a table with a pivot about its bottom edge at ``+x`` (along the narrow side).

    Attributes:
        points: The cloud, shape (N, 3), world frame (z up, table at ``origin[2]``).
        center: Box centre, shape (3,).
        rotation: Box axes as columns (x long, y narrow = the contact normal, z up), shape (3, 3).
        extents: Box sizes, shape (3,).
        edge_mid: Midpoint of the pivot edge, shape (3,).
        screw: The pivot screw (the direction that lifts the centre of mass).
        env: The edge's two ends as table contacts (normal +z).
    """

    points: Array
    center: Array
    rotation: Array
    extents: Array
    edge_mid: Array
    screw: Screw
    env: tuple[EnvContact, ...]


def yaw(angle: float) -> Array:
    """Rotation about z by ``angle`` radians, shape (3, 3)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def box_scene(
    extents: ArrayLike = (0.16, 0.06, 0.21),
    angle: float = 0.6,
    origin: ArrayLike = (0.5, 0.1, 0.0),
    n: int = 4000,
    seed: int = 0,
    noise: float = 0.0,
) -> BoxScene:
    """Sample a box on a table.

    Args:
        extents: Box sizes (x, y, z), metres.
        angle: Yaw of the box, radians.
        origin: Where the box's bottom centre stands, metres.
        n: Number of points.
        seed: Sampling seed.
        noise: Standard deviation of Gaussian noise on the points, metres.
    """
    rng = np.random.default_rng(seed)
    ext = np.asarray(extents, dtype=np.float64)
    half = ext / 2
    rot = yaw(angle)
    center = np.asarray(origin, dtype=np.float64) + np.array([0.0, 0.0, half[2]])
    local = rng.uniform(-half, half, (n, 3))
    face = rng.choice(5, n)  # +x, -x, +y, -y, top
    axis = np.array([0, 0, 1, 1, 2])[face]
    sign = np.array([1.0, -1.0, 1.0, -1.0, 1.0])[face]
    local[np.arange(n), axis] = sign * half[axis]
    if noise:
        local += rng.normal(0.0, noise, local.shape)
    points = local @ rot.T + center
    edge_mid = center + rot @ np.array([half[0], 0.0, -half[2]])
    along = rot[:, 1]
    direction = along if np.cross(along, center - edge_mid)[2] > 0 else -along
    ends = (edge_mid - along * half[1], edge_mid + along * half[1])
    env = tuple(EnvContact((float(p[0]), float(p[1]), float(p[2])), (0.0, 0.0, 1.0)) for p in ends)
    return BoxScene(points, center, rot, ext, edge_mid, screw_from_axis_point(direction, edge_mid), env)


class PivotTask(NamedTuple):
    """A pivot about a bottom edge of a cloud's gravity-aligned box.

    Attributes:
        screw: Along the edge, through its midpoint, in the direction that lifts the centre.
        env: The edge's two ends as table contacts (normal +z).
        edge_mid: The edge's midpoint, shape (3,).
    """

    screw: Screw
    env: tuple[EnvContact, ...]
    edge_mid: Array


def pivot_task(points: ArrayLike, side: int = 1) -> PivotTask:
    """The pivot task of DESIGN.md for a box-like cloud standing on a table (z up).

    The edge is the bottom edge of the gravity-aligned box at ``side`` (+1 or -1) along its long
    axis, parallel to the narrow axis (perpendicular to the faces the fingers touch).
    """
    from screwmetric.geometry.obb import gravity_aligned_box

    box = gravity_aligned_box(points)
    long_axis, narrow_axis, up = box.rotation.T
    mid = box.center + side * long_axis * box.extents[0] / 2 - up * box.extents[2] / 2
    direction = narrow_axis if np.cross(narrow_axis, box.center - mid)[2] > 0 else -narrow_axis
    ends = [mid + s * narrow_axis * box.extents[1] / 2 for s in (-1.0, 1.0)]
    env = tuple(EnvContact((float(e[0]), float(e[1]), float(e[2])), (0.0, 0.0, 1.0)) for e in ends)
    return PivotTask(screw_from_axis_point(direction, mid), env, mid)
