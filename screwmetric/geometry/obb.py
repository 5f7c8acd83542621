"""Oriented bounding boxes of a cloud, and the object frame {O} built on one.

Three box methods (DESIGN.md section 2, step 2):

* :func:`gravity_aligned_box` (the default): one axis is ``up``; the footprint is the
  minimum-area rectangle of the cloud projected on the plane normal to ``up`` (rotating calipers
  over the 2-D convex hull); the extent along ``up`` is max - min of the heights.
* :func:`minimal_box`: open3d's minimal oriented bounding box (no axis tied to gravity).
* :func:`pca_box`: axes = principal axes of the cloud's covariance.

Numbering (also in docs/geometry.md). For a box with rotation columns ``(a0, a1, a2)`` and
``extents`` ``(e0, e1, e2)``:

* vertex ``i`` (0..7) sits at ``center + sum_k s_k(i) * e_k / 2 * a_k`` with ``s_k(i) = +1`` if
  bit ``k`` of ``i`` is set and ``-1`` otherwise (vertex 0 is the all-minus corner, vertex 7 the
  all-plus corner);
* face ``2k`` is the ``+a_k`` face and face ``2k + 1`` the ``-a_k`` face; its outward normal is
  ``+a_k`` or ``-a_k``.

In the object frame {O} (:func:`object_frame`) the axes are ``x, y, z`` with ``z = up``, ``y`` the
normal of the contact faces and ``x = y x z``, so faces 0/1 are +x/-x, 2/3 the contact faces
+y/-y, 4 the top and 5 the bottom (the support side).
"""

from __future__ import annotations

from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from screwmetric.errors import DegenerateCloudError, InvalidInputError
from screwmetric.geometry.cloud import check_spans_volume, validate_points
from screwmetric.geometry.se3 import make_transform

Vector = NDArray[np.float64]
BoxMethod = Literal["gravity", "minimal", "pca"]

#: Face names in {O}, indexed by face number.
OBJECT_FACE_NAMES = ("+x", "-x", "+y", "-y", "+z", "-z")


class OrientedBox(NamedTuple):
    """A box in some frame F (the request frame unless said otherwise).

    Attributes:
        center: Box centre in F, shape (3,), metres.
        rotation: Shape (3, 3), proper rotation; column k is box axis k expressed in F.
        extents: Full side lengths along the box axes, shape (3,), metres.
    """

    center: Vector
    rotation: NDArray[np.float64]
    extents: Vector

    def transform(self) -> NDArray[np.float64]:
        """``T_F,box`` (box coordinates to F), shape (4, 4)."""
        return make_transform(self.rotation, self.center)

    def vertices(self) -> NDArray[np.float64]:
        """The 8 corners in F, shape (8, 3), numbered as in the module docstring."""
        return box_vertices(self)

    def face_normals(self) -> NDArray[np.float64]:
        """Outward unit normals of faces 0..5 in F, shape (6, 3)."""
        axes = self.rotation.T
        return np.stack([axes[0], -axes[0], axes[1], -axes[1], axes[2], -axes[2]])

    def face_centers(self) -> NDArray[np.float64]:
        """Centres of faces 0..5 in F, shape (6, 3), metres."""
        half = 0.5 * self.extents[[0, 0, 1, 1, 2, 2]]
        return self.center + self.face_normals() * half[:, None]

    def volume(self) -> float:
        """Volume, cubic metres."""
        return float(np.prod(self.extents))


def box_vertices(box: OrientedBox) -> NDArray[np.float64]:
    """The 8 corners of ``box``, shape (8, 3): vertex i has sign +1 on axis k iff bit k of i is set."""
    idx = np.arange(8)
    signs = np.stack([(idx >> k) & 1 for k in range(3)], axis=1) * 2.0 - 1.0
    return np.asarray(box.center + (signs * (0.5 * box.extents)) @ box.rotation.T, dtype=np.float64)


def orthonormal_complement(axis: Vector) -> tuple[Vector, Vector]:
    """Two unit vectors ``(u, v)`` with ``(u, v, axis)`` a right-handed orthonormal basis.

    ``u`` is the world axis least aligned with ``axis`` made orthogonal to it (world x first on
    ties), so for ``axis = +z`` the result is ``(+x, +y)``.

    Args:
        axis: Unit vector, shape (3,).
    """
    seed = np.eye(3)[int(np.argmin(np.abs(axis)))]
    u = seed - (seed @ axis) * axis
    u /= np.linalg.norm(u)
    return u, np.cross(axis, u)


def _unit_up(up: ArrayLike) -> Vector:
    vec = np.asarray(up, dtype=np.float64)
    if vec.shape != (3,) or not np.all(np.isfinite(vec)):
        raise InvalidInputError(f"up must be 3 finite numbers, got {vec.tolist()}", field="up")
    norm = float(np.linalg.norm(vec))
    if norm < 1e-9:
        raise InvalidInputError("up must be a non-zero direction (gravity points along -up)", field="up")
    return vec / norm


class Rectangle2D(NamedTuple):
    """A rectangle in the plane.

    Attributes:
        center: Shape (2,).
        axes: Shape (2, 2); row k is unit side direction k; rows are right-handed.
        extents: Side lengths along the two axes, shape (2,); ``extents[0] >= extents[1]``.
    """

    center: Vector
    axes: NDArray[np.float64]
    extents: Vector


#: Directions of the Akl-Toussaint prefilter (8, every 45 degrees), shape (8, 2).
_OCTAGON = np.stack([np.cos(np.arange(8) * np.pi / 4), np.sin(np.arange(8) * np.pi / 4)], axis=1)


def _hull_candidates(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Drop the points strictly inside the octagon of extreme points (Akl-Toussaint).

    They cannot be hull vertices, so the hull stays exact and Qhull sees a few hundred points
    instead of 10^5.
    """
    if points.shape[0] < 64:
        return points
    proj = _OCTAGON @ points.T  # (8, N): rows contiguous, so the reductions below are fast
    poly = points[np.argmax(proj, axis=1)]  # extreme point per direction, counter-clockwise
    edges = np.roll(poly, -1, axis=0) - poly
    keep = edges[:, 0] ** 2 + edges[:, 1] ** 2 > 0
    poly, edges = poly[keep], edges[keep]
    if poly.shape[0] < 3:
        return points
    # Inside = strictly left of every (counter-clockwise) edge: n_e . p > n_e . v_e, n_e = (-e_y, e_x).
    normals = np.stack([-edges[:, 1], edges[:, 0]], axis=1)
    offsets = np.sum(normals * poly, axis=1) + 1e-12
    inside = np.all(normals @ points.T > offsets[:, None], axis=0)
    kept: NDArray[np.float64] = points[~inside]
    return kept


def min_area_rectangle(points_2d: ArrayLike) -> Rectangle2D:
    """Minimum-area enclosing rectangle of planar points (rotating calipers on the hull).

    The optimal rectangle has a side collinear with a hull edge, so every hull edge direction is
    tried at once: hull vertices are projected on each edge direction and its normal and the
    smallest product of spans wins. The first axis is the longer side, signed so that its first
    non-zero coordinate is positive.

    Args:
        points_2d: Shape (N, 2), N >= 3, not collinear.

    Returns:
        The rectangle.

    Raises:
        DegenerateCloudError: the points are collinear or coincident (no 2-D hull).
    """
    from scipy.spatial import ConvexHull, QhullError

    pts = _hull_candidates(np.asarray(points_2d, dtype=np.float64))
    try:
        hull = pts[ConvexHull(pts).vertices]
    except (QhullError, ValueError) as exc:
        raise DegenerateCloudError(
            "the cloud's footprint on the plane normal to up is a line or a point; "
            "check `up` or send a view that shows the object's width",
            field="points",
        ) from exc
    edges = np.roll(hull, -1, axis=0) - hull
    lengths = np.linalg.norm(edges, axis=1)
    dirs = edges[lengths > 0] / lengths[lengths > 0, None]
    normals = np.stack([-dirs[:, 1], dirs[:, 0]], axis=1)
    along = hull @ dirs.T  # (h, e)
    across = hull @ normals.T
    span_a = along.max(axis=0) - along.min(axis=0)
    span_b = across.max(axis=0) - across.min(axis=0)
    best = int(np.argmin(span_a * span_b))
    d, n = dirs[best], normals[best]
    mid_a = 0.5 * (along[:, best].max() + along[:, best].min())
    mid_b = 0.5 * (across[:, best].max() + across[:, best].min())
    center = mid_a * d + mid_b * n
    ext = np.array([span_a[best], span_b[best]])
    if ext[1] > ext[0]:
        d, n, ext = n, -d, ext[::-1].copy()
    lead = d[np.flatnonzero(np.abs(d) > 1e-12)[0]]
    if lead < 0:
        d, n = -d, -n
    return Rectangle2D(center, np.stack([d, n]), ext)


def gravity_aligned_box(points: ArrayLike, up: ArrayLike = (0.0, 0.0, 1.0)) -> OrientedBox:
    """Gravity-aligned bounding box: axis 2 is ``up``, the footprint a minimum-area rectangle.

    Args:
        points: Cloud, shape (N, 3), metres, N >= 4, spanning a volume.
        up: The direction opposite to gravity in the cloud's frame, shape (3,) (any length).

    Returns:
        The box in the cloud's frame: column 0 of ``rotation`` is the longer footprint side,
        column 1 = ``up x column 0``, column 2 = ``up`` (unit).

    Raises:
        InvalidPointsError, TooFewPointsError, DegenerateCloudError: see
            :func:`~screwmetric.geometry.cloud.validate_points` and
            :func:`~screwmetric.geometry.cloud.check_spans_volume`.

    Example:
        >>> pts = np.array([[x, y, z] for x in (0, 0.2) for y in (0, 0.1) for z in (0, 0.3)])
        >>> gravity_aligned_box(pts).extents.round(6).tolist()
        [0.2, 0.1, 0.3]
    """
    pts = validate_points(points, min_points=4)
    check_spans_volume(pts)
    z = _unit_up(up)
    u, v = orthonormal_complement(z)
    heights = pts @ z
    rect = min_area_rectangle(np.stack([pts @ u, pts @ v], axis=1))
    ax0 = rect.axes[0, 0] * u + rect.axes[0, 1] * v
    ax1 = np.cross(z, ax0)
    h_lo, h_hi = float(heights.min()), float(heights.max())
    center = rect.center[0] * u + rect.center[1] * v + 0.5 * (h_lo + h_hi) * z
    return OrientedBox(center, np.stack([ax0, ax1, z], axis=1), np.array([*rect.extents, h_hi - h_lo]))


def _right_handed(rotation: NDArray[np.float64]) -> NDArray[np.float64]:
    """The nearest orthonormal matrix (polar factor via SVD), made a proper rotation."""
    u, _, vt = np.linalg.svd(np.asarray(rotation, dtype=np.float64))
    rot: NDArray[np.float64] = u @ vt
    if np.linalg.det(rot) < 0:
        rot[:, 2] = -rot[:, 2]
    return rot


def _box_from_axes(points: NDArray[np.float64], rotation: NDArray[np.float64]) -> OrientedBox:
    """Tightest box with the given axes: centre and extents from the projections' ranges."""
    proj = points @ rotation
    lo, hi = proj.min(axis=0), proj.max(axis=0)
    return OrientedBox(rotation @ (0.5 * (lo + hi)), rotation, hi - lo)


def pca_box(points: ArrayLike) -> OrientedBox:
    """Box on the cloud's principal axes (largest variance first, right-handed).

    Args:
        points: Shape (N, 3), metres, N >= 4, spanning a volume.

    Returns:
        The box in the cloud's frame.
    """
    pts = validate_points(points, min_points=4)
    check_spans_volume(pts)
    centred = pts - pts.mean(axis=0)
    _, vecs = np.linalg.eigh(centred.T @ centred)
    return _box_from_axes(pts, _right_handed(vecs[:, ::-1]))


def minimal_box(points: ArrayLike) -> OrientedBox:
    """open3d's minimal-volume oriented bounding box (``get_minimal_oriented_bounding_box``).

    Args:
        points: Shape (N, 3), metres, N >= 4, spanning a volume.

    Returns:
        The box in the cloud's frame, rotation made right-handed.

    Raises:
        DegenerateCloudError: open3d could not build a hull of the points.
    """
    pts = validate_points(points, min_points=4)
    check_spans_volume(pts)
    import open3d as o3d

    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    try:
        obb = cloud.get_minimal_oriented_bounding_box(robust=False)
    except RuntimeError as exc:
        raise DegenerateCloudError(f"open3d could not fit a minimal box: {exc}", field="points") from exc
    return _box_from_axes(pts, _right_handed(np.asarray(obb.R)))


def bounding_box(points: ArrayLike, method: BoxMethod = "gravity", up: ArrayLike = (0.0, 0.0, 1.0)) -> OrientedBox:
    """Dispatch to one of the three box methods by name.

    Args:
        points: Shape (N, 3), metres.
        method: ``"gravity"`` (default), ``"minimal"`` or ``"pca"``.
        up: Used by ``"gravity"`` only, shape (3,).

    Raises:
        InvalidInputError: unknown ``method``.
    """
    if method == "gravity":
        return gravity_aligned_box(points, up)
    if method == "minimal":
        return minimal_box(points)
    if method == "pca":
        return pca_box(points)
    raise InvalidInputError(f"unknown bbox method {method!r}; use 'gravity', 'minimal' or 'pca'", field="bbox_method")


def object_frame(box: OrientedBox, up: ArrayLike = (0.0, 0.0, 1.0), contact_axis: int = 0) -> OrientedBox:
    """The object frame {O} on a box, for one choice of contact faces.

    {O} has its origin at the box centre, ``z`` = the box axis nearest to ``up`` (signed to point
    up; exactly ``up`` for a gravity-aligned box), ``y`` = the normal of the contact faces and
    ``x = y x z``. The two box axes other than ``z``, in the box's own order, are the candidates
    for ``y``: ``contact_axis`` 0 or 1 picks one.

    Args:
        box: A box in the request frame.
        up: Shape (3,), the request's up direction.
        contact_axis: 0 or 1, which horizontal box axis is the contact-face normal.

    Returns:
        The same box re-expressed with rotation columns ``(x, y, z)`` of {O} in the request frame,
        so ``result.transform()`` is ``T_request,O`` and ``result.extents`` are the sizes along
        x, y (the jaw separation) and z (height).

    Raises:
        InvalidInputError: ``contact_axis`` not 0 or 1, or ``up`` invalid.
    """
    if contact_axis not in (0, 1):
        raise InvalidInputError(f"contact_axis must be 0 or 1, got {contact_axis}", field="contact_axis")
    z_dir = _unit_up(up)
    dots = box.rotation.T @ z_dir
    k = int(np.argmax(np.abs(dots)))
    z = box.rotation[:, k] * np.sign(dots[k])
    horizontal = [i for i in range(3) if i != k]
    j = horizontal[contact_axis]
    i = horizontal[1 - contact_axis]
    y = box.rotation[:, j]
    x = np.cross(y, z)
    rot = np.stack([x, y, z], axis=1)
    extents = np.array([box.extents[i], box.extents[j], box.extents[k]])
    return OrientedBox(box.center.copy(), rot, extents)
