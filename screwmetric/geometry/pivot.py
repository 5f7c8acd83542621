"""The pivot about a bottom edge of a box: its task screw and the edge's two ends as environment contacts.

Convention (one for data generation, the harness's tasks and the benchmark scenes). The box is an
:class:`~screwmetric.geometry.obb.OrientedBox` standing on its support: axis 2 (``a2``) is up and
the bottom face (face 5, ``-a2``) lies on the support. Its faces are numbered as in
:mod:`screwmetric.geometry.obb` (face ``2k`` is ``+a_k``, face ``2k + 1`` is ``-a_k``). The pivot
edge is where vertical face ``face`` (0..3) meets the bottom:

* face 0 / 1 (``+a0`` / ``-a0``): the edge at ``+-e0/2`` along ``a0``, running along ``a1``;
* face 2 / 3 (``+a1`` / ``-a1``): the edge at ``+-e1/2`` along ``a1``, running along ``a0``.

The screw passes through the edge's midpoint ``p`` and points along the edge, in the direction
``l`` for which a positive (right-handed) turn lifts the centre ``c``: ``(l x (c - p)) . a2 > 0``.
The environment contacts are the edge's two ends, first the one at ``p - e/2 * a`` (``a`` the
box axis the edge runs along, ``e`` its extent), each with the support's inward normal ``a2``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.obb import OrientedBox, fit_box
from screwmetric.geometry.screw import Screw, screw_from_axis_point

Vector = NDArray[np.float64]

#: For each vertical face 0..3: the box axis it is normal to, its side, and the axis its bottom edge runs along.
_EDGES = ((0, 1.0, 1), (0, -1.0, 1), (1, 1.0, 0), (1, -1.0, 0))


@dataclass(frozen=True)
class EnvContact:
    """An environment point contact (e.g. an end of a pivot edge on the support), in the request frame.

    Attributes:
        point: Where the environment touches the object, metres.
        normal: Unit normal into the object (the support pushes along it).
    """

    point: tuple[float, float, float]
    normal: tuple[float, float, float]


#: Environment contacts as :attr:`EdgePivot.env` gives them (the planner's ``PlanOptions.env_contacts``).
EnvContacts = tuple[EnvContact, ...]


@dataclass(frozen=True)
class EdgePivot:
    """The pivot about one bottom edge of a box, in the box's frame of reference (module docstring).

    Attributes:
        axis: Unit direction of the screw, along the edge (the sense that lifts the centre), shape (3,).
        edge_mid: Midpoint of the edge, a point of the screw, shape (3,), metres.
        screw: The line through ``edge_mid`` along ``axis``.
        env_points: The edge's two ends, shape (2, 3), metres.
        env_normals: Their inward normals (the box's up), shape (2, 3).
    """

    axis: Vector
    edge_mid: Vector
    screw: Screw
    env_points: Vector
    env_normals: Vector

    @property
    def env(self) -> EnvContacts:
        """The edge's two ends as :class:`EnvContact` (plain floats)."""
        return tuple(
            EnvContact((float(p[0]), float(p[1]), float(p[2])), (float(n[0]), float(n[1]), float(n[2])))
            for p, n in zip(self.env_points, self.env_normals, strict=True)
        )


def pivot_edge(box: OrientedBox, face: int) -> EdgePivot:
    """The pivot about the bottom edge of vertical face ``face`` of ``box``.

    Args:
        box: A box whose axis 2 is up, its bottom on the support (e.g. a gravity-aligned box).
        face: 0 (``+a0``), 1 (``-a0``), 2 (``+a1``) or 3 (``-a1``): the face whose bottom edge turns.

    Returns:
        The screw along that edge through its midpoint, directed so that a positive turn lifts the
        box's centre, and the edge's ends as contacts with normal ``+a2``.

    Raises:
        InvalidInputError: ``face`` is not 0..3.

    Example:
        >>> box = OrientedBox(np.zeros(3), np.eye(3), np.array([0.2, 0.1, 0.3]))
        >>> pivot = pivot_edge(box, 0)
        >>> pivot.edge_mid.tolist(), pivot.axis.tolist()
        ([0.1, 0.0, -0.15], [0.0, -1.0, 0.0])
    """
    if face not in range(4):
        raise InvalidInputError(f"face must be a vertical face 0..3 of the box, got {face!r}", field="face")
    normal_axis, side, along_axis = _EDGES[face]
    axes = box.rotation.T
    half = box.extents / 2
    up = axes[2]
    along = axes[along_axis]
    mid = box.center + side * axes[normal_axis] * half[normal_axis] - up * half[2]
    direction = along if float(np.cross(along, box.center - mid) @ up) > 0 else -along
    ends = np.stack([mid - along * half[along_axis], mid + along * half[along_axis]])
    axis = np.array(direction, dtype=np.float64)
    return EdgePivot(axis, mid, screw_from_axis_point(axis, mid), ends, np.tile(up, (2, 1)))


def pivot_task(points: ArrayLike, side: int = 1) -> EdgePivot:
    """The pivot task of DESIGN.md for a box-like cloud standing on a table (z up).

    The box is the one the planner fits by default (the gravity-aligned, edge-fitted box of the
    conditioned cloud); the edge is its bottom edge at ``side`` (+1 or -1) along the long axis
    (face 0 or 1), parallel to the narrow axis (perpendicular to the faces the fingers touch).

    Args:
        points: The cloud, shape (N, 3), metres, z up.
        side: +1 for the edge at ``+a0``, -1 for the one at ``-a0``.
    """
    from screwmetric.geometry.conditioning import condition_cloud

    up = np.array([0.0, 0.0, 1.0])
    conditioned = condition_cloud(np.asarray(points, dtype=np.float64), up)
    box = fit_box(conditioned.points, "gravity", up, "edge_fit", conditioned.spacing).box
    return pivot_edge(box, 0 if side > 0 else 1)
