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
from screwmetric.geometry.rectangle import YAW_SAMPLE, min_area_rectangle, robust_footprint_axes
from screwmetric.geometry.se3 import make_transform
from screwmetric.geometry.vectors import cross

Vector = NDArray[np.float64]
BoxMethod = Literal["gravity", "minimal", "pca"]
#: How extents are taken along the box axes: ``min_max`` of the points, or ``edge_fit``
#: (:mod:`screwmetric.geometry.edges`: each face fitted with a model of the sensor noise).
ExtentEstimator = Literal["min_max", "edge_fit"]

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
    return u, cross(axis, u)


def _unit_up(up: ArrayLike) -> Vector:
    vec = np.asarray(up, dtype=np.float64)
    if vec.shape != (3,) or not np.all(np.isfinite(vec)):
        raise InvalidInputError(f"up must be 3 finite numbers, got {vec.tolist()}", field="up")
    norm = float(np.linalg.norm(vec))
    if norm < 1e-9:
        raise InvalidInputError("up must be a non-zero direction (gravity points along -up)", field="up")
    return vec / norm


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
    ax1 = cross(z, ax0)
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


class BoxFit(NamedTuple):
    """A box and what its extent estimator measured.

    Attributes:
        box: The box.
        estimator: ``min_max`` or ``edge_fit``.
        noise: The cloud's noise standard deviation as the edge fit measured it, metres
            (:func:`~screwmetric.geometry.edges.fit_faces`; ``None`` for ``min_max``, or when no
            face had enough points to fit).
    """

    box: OrientedBox
    estimator: str
    noise: float | None


#: The edge fit runs on at most this many points (a fixed stride through the cloud, the spacing
#: scaled to match): a face's place is as well measured from 5,000 points as from 200,000.
EDGE_FIT_SAMPLE = 5000
#: The bottom of a gravity-aligned box is the k-th lowest point, k = max(3, this fraction of N).
BOTTOM_TRIM = 0.001


def _ranges(
    proj: NDArray[np.float64], estimator: ExtentEstimator, spacing: float | None, bottom_axis: int | None = None
) -> tuple[Vector, Vector, float | None]:
    """Lower and upper face positions along each column of ``proj`` (N, 3), and the noise.

    With ``edge_fit``, every face is fitted (:mod:`screwmetric.geometry.edges`) except the lower
    face along ``bottom_axis`` (``up`` of a gravity-aligned box): an object's bottom is never seen
    (its support hides it) and nothing of the object lies below its lowest measured points, where
    it meets the support (mask bleed onto the table lands there too), so that face is the
    ``max(3, BOTTOM_TRIM * N)``-th lowest point: the lowest but for a few strays.
    """
    if estimator == "min_max":
        return proj.min(axis=0), proj.max(axis=0), None
    if estimator != "edge_fit":
        raise InvalidInputError(f"unknown extent estimator {estimator!r}", field="estimator")
    from screwmetric.geometry.edges import fit_faces, fit_scale

    fits, noise = fit_faces(proj, fit_scale(spacing) if spacing is not None else 1.0)
    lo = np.array([f[0].position for f in fits])
    hi = np.array([f[1].position for f in fits])
    if bottom_axis is not None:
        k = min(proj.shape[0] - 1, max(2, int(BOTTOM_TRIM * proj.shape[0])))
        lo[bottom_axis] = float(np.partition(proj[:, bottom_axis], k)[k])
    thin = hi - lo < 1e-4  # a face pair closer than the fit resolves: keep the points' range
    if thin.any():
        lo[thin], hi[thin] = proj.min(axis=0)[thin], proj.max(axis=0)[thin]
    return lo, hi, noise


def _box_from_axes(
    points: NDArray[np.float64],
    rotation: NDArray[np.float64],
    estimator: ExtentEstimator = "min_max",
    spacing: float | None = None,
    bottom_axis: int | None = None,
) -> BoxFit:
    """The box with the given axes: centre and extents from the faces along each axis."""
    lo, hi, noise = _ranges((rotation.T @ points.T).T, estimator, spacing, bottom_axis)  # (N, 3), by column
    return BoxFit(OrientedBox(rotation @ (0.5 * (lo + hi)), rotation, hi - lo), estimator, noise)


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
    return _box_from_axes(pts, _right_handed(vecs[:, ::-1])).box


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
    return _box_from_axes(pts, _right_handed(np.asarray(obb.R))).box


def bounding_box(points: ArrayLike, method: BoxMethod = "gravity", up: ArrayLike = (0.0, 0.0, 1.0)) -> OrientedBox:
    """Dispatch to one of the three box methods by name (extents from min/max).

    Args:
        points: Shape (N, 3), metres.
        method: ``"gravity"`` (default), ``"minimal"`` or ``"pca"``.
        up: Used by ``"gravity"`` only, shape (3,).

    Raises:
        InvalidInputError: unknown ``method``.
    """
    return fit_box(points, method, up).box


def _robust_gravity_axes(points: NDArray[np.float64], up: ArrayLike) -> NDArray[np.float64]:
    """Gravity-aligned axes whose footprint yaw strays cannot turn (columns x, y = up x x, up)."""
    z = _unit_up(up)
    u, v = orthonormal_complement(z)
    sample = points[:: max(1, points.shape[0] // YAW_SAMPLE)]  # the points the yaw search takes, projected alone
    sides = robust_footprint_axes(np.stack([sample @ u, sample @ v]).T)  # (n, 2), by column
    ax0 = sides[0, 0] * u + sides[0, 1] * v
    return np.stack([ax0, cross(z, ax0), z], axis=1)


def fit_box(
    points: ArrayLike,
    method: BoxMethod = "gravity",
    up: ArrayLike = (0.0, 0.0, 1.0),
    estimator: ExtentEstimator = "min_max",
    spacing: float | None = None,
) -> BoxFit:
    """A box by one of the three methods, its extents by ``estimator``.

    The axes come from the method (for ``gravity``: ``up`` and the minimum-area footprint
    rectangle's sides, or with ``edge_fit`` the sides of least trimmed area,
    :func:`~screwmetric.geometry.rectangle.robust_footprint_axes`); the faces along each axis
    from ``estimator``. For ``gravity``, axis 0 stays the longer footprint side, and the bottom
    is the lowest points' (see :func:`_ranges`).

    Args:
        points: Shape (N, 3), metres, N >= 4, spanning a volume.
        method: ``"gravity"`` (default), ``"minimal"`` or ``"pca"``.
        up: Used by ``"gravity"`` only, shape (3,).
        estimator: ``"min_max"`` (every point counts) or ``"edge_fit"`` (robust to noise).
        spacing: Typical distance between neighbouring points, metres: the edge fit of a sparse
            cloud runs at a coarser scale (:func:`~screwmetric.geometry.edges.fit_scale`). With
            ``edge_fit`` a cloud of more than :data:`EDGE_FIT_SAMPLE` points is fitted on a
            stride through it.

    Raises:
        InvalidInputError: unknown ``method`` or ``estimator``.
    """
    pts = validate_points(points, min_points=4)
    if estimator == "edge_fit" and pts.shape[0] > EDGE_FIT_SAMPLE:  # the faces need no more points than this
        stride = int(np.ceil(pts.shape[0] / EDGE_FIT_SAMPLE))
        pts = pts[::stride]
        spacing = None if spacing is None else spacing * float(np.sqrt(stride))
    if method == "gravity":
        if estimator == "min_max":
            return BoxFit(gravity_aligned_box(pts, up), "min_max", None)
        else:
            check_spans_volume(pts)
            rotation = _robust_gravity_axes(pts, up)
        fit = _box_from_axes(pts, rotation, estimator, spacing, bottom_axis=2)
        ext = fit.box.extents
        if ext[1] > ext[0]:  # the robust footprint's longer side is the other one
            rot = np.stack([rotation[:, 1], -rotation[:, 0], rotation[:, 2]], axis=1)
            fit = fit._replace(box=OrientedBox(fit.box.center, rot, ext[[1, 0, 2]]))
        return fit
    if method == "minimal":
        rotation = minimal_box(pts).rotation
    elif method == "pca":
        rotation = pca_box(pts).rotation
    else:
        raise InvalidInputError(
            f"unknown bbox method {method!r}; use 'gravity', 'minimal' or 'pca'", field="bbox_method"
        )
    return _box_from_axes(pts, rotation, estimator, spacing)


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
    x = cross(y, z)
    rot = np.stack([x, y, z], axis=1)
    extents = np.array([box.extents[i], box.extents[j], box.extents[k]])
    return OrientedBox(box.center.copy(), rot, extents)
