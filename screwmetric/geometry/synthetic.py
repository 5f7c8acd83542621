"""Synthetic scenes: a box standing on a table, sampled as a cloud, with its pivot task (numpy only).

Used by ``screwgrasp bench`` and by tests across the tree. :func:`box_scene` covers every face
but the bottom (the table hides it), optionally with Gaussian noise. :func:`sensor_scene` is what
a depth camera gives, with the truth known: points spread over the seen faces by area, Gaussian
noise, stray points near the object, and optionally the table around it and a second box beside
it (a scene crop). The pivot is :func:`screwmetric.geometry.pivot.pivot_edge` about the bottom
edge at ``+x`` (face 0, along the narrow side).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from screwmetric.geometry.obb import OrientedBox
from screwmetric.geometry.pivot import EnvContacts, pivot_edge
from screwmetric.geometry.screw import Screw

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
        env: The edge's two ends as table contacts (normal +z), each a
            :class:`~screwmetric.geometry.pivot.EnvContact`.
    """

    points: Array
    center: Array
    rotation: Array
    extents: Array
    edge_mid: Array
    screw: Screw
    env: EnvContacts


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
    pivot = pivot_edge(OrientedBox(center, rot, ext), 0)
    return BoxScene(points, center, rot, ext, pivot.edge_mid, pivot.screw, pivot.env)


#: Faces of a box as (axis, sign) in its own frame; the bottom (2, -1) is never seen.
_SEEN_FACES = ((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0), (2, 1.0))


def _surface(rng: np.random.Generator, extents: Array, n: int, faces: tuple[tuple[int, float], ...]) -> Array:
    """``n`` points uniform over the given faces of a box centred at its origin (by area)."""
    half = extents / 2
    areas = np.array([np.prod(np.delete(extents, axis)) for axis, _ in faces])
    counts = rng.multinomial(n, areas / areas.sum())
    parts = []
    for (axis, sign), count in zip(faces, counts, strict=True):
        local = rng.uniform(-half, half, (int(count), 3))
        local[:, axis] = sign * half[axis]
        parts.append(local)
    return np.concatenate(parts)


class SensorScene(NamedTuple):
    """A box as a depth camera sees it, with the truth.

    Attributes:
        points: The cloud, shape (N, 3), world frame (z up, table top at ``origin[2]``).
        truth: The box (``center``, ``rotation``, ``extents``) and its pivot task, as in
            :class:`BoxScene` (``truth.points`` holds the object's points alone, noise included).
        object_points: Rows of ``points`` that are the object's surface (not strays, table or the
            other box), shape (M,).
        neighbour_center: Centre of the second box, or ``None``.
    """

    points: Array
    truth: BoxScene
    object_points: NDArray[np.int64]
    neighbour_center: Array | None


def sensor_scene(
    extents: ArrayLike = (0.16, 0.07, 0.21),
    angle: float = 0.6,
    origin: ArrayLike = (0.5, 0.1, 0.0),
    n: int = 20000,
    noise: float = 0.001,
    outliers: float = 0.0,
    outlier_range: float = 0.03,
    table: float | None = None,
    neighbour: float | None = None,
    seed: int = 0,
) -> SensorScene:
    """A box on a table as a depth camera gives it (module docstring).

    Args:
        extents: Box sizes (x long, y narrow, z up), metres.
        angle: Yaw of the box, radians.
        origin: Where the box's bottom centre stands, metres.
        n: Points on the object's seen faces (every face but the bottom, by area).
        noise: Standard deviation of the Gaussian noise on every point, metres.
        outliers: Stray points, as a fraction of ``n``: uniform in the shell between the box and
            ``outlier_range`` outside it (registration error, flying pixels).
        outlier_range: How far outside the box the strays reach, metres.
        table: Side of a square patch of table points around the box, metres (the table's
            density is the object's), or ``None``.
        neighbour: Gap between the box's +x face and a second 6 x 6 x 12 cm box, metres, or
            ``None``.
        seed: Sampling seed.
    """
    rng = np.random.default_rng(seed)
    ext = np.asarray(extents, dtype=np.float64)
    truth = box_scene(ext, angle, origin, n=4, seed=seed)
    rot, center = truth.rotation, truth.center
    local = _surface(rng, ext, n, _SEEN_FACES)
    density = n / float(sum(np.prod(np.delete(ext, axis)) for axis, _ in _SEEN_FACES))
    parts = [local]
    n_out = round(outliers * n)
    if n_out:
        strays = np.zeros((0, 3))
        while strays.shape[0] < n_out:
            draw = rng.uniform(-ext / 2 - outlier_range, ext / 2 + outlier_range, (4 * n_out, 3))
            draw = draw[np.any(np.abs(draw) > ext / 2, axis=1) & (draw[:, 2] > -ext[2] / 2)]
            strays = np.vstack([strays, draw])
        parts.append(strays[:n_out])
    world = [np.concatenate(parts) + rng.normal(0.0, noise, (local.shape[0] + n_out, 3))]
    world[0] = world[0] @ rot.T + center
    neighbour_center = None
    if table is not None:
        patch = rng.uniform(-table / 2, table / 2, (int(density * table * table), 2))
        in_box = np.all(np.abs(patch @ rot[:2, :2]) <= ext[:2] / 2, axis=1)
        flat = np.zeros((int(np.count_nonzero(~in_box)), 3))
        flat[:, :2] = patch[~in_box] + center[:2]
        flat[:, 2] = float(np.asarray(origin, dtype=np.float64)[2])
        world.append(flat + rng.normal(0.0, noise, flat.shape))
    if neighbour is not None:
        other = np.array([0.06, 0.06, 0.12])
        offset = ext[0] / 2 + neighbour + other[0] / 2
        neighbour_center = center + rot[:, 0] * offset + np.array([0.0, 0.0, (other[2] - ext[2]) / 2])
        pts = _surface(rng, other, int(density * 4 * other[0] * other[2]), _SEEN_FACES)
        world.append(pts @ rot.T + neighbour_center + rng.normal(0.0, noise, pts.shape))
    points = np.concatenate(world)
    obj = np.arange(local.shape[0], dtype=np.int64)
    order = rng.permutation(points.shape[0])  # a camera's points come in no particular order
    rank = np.empty_like(order)
    rank[order] = np.arange(order.shape[0])
    truth = truth._replace(points=world[0][: local.shape[0]])
    return SensorScene(points[order], truth, np.sort(rank[obj]), neighbour_center)
