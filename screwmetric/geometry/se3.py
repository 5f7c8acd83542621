"""Rigid transforms (SE(3)) as 4x4 homogeneous matrices.

Conventions (DESIGN.md section 3): column vectors, ``T = [[R, p], [0, 1]]``, ``T_AB`` maps
coordinates in frame B to frame A, so ``T_AC = compose(T_AB, T_BC)``. Quaternions are
``(x, y, z, w)`` (ROS and PyBullet order), unit norm, returned with ``w >= 0``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from screwmetric.errors import InvalidTransformError

Matrix = NDArray[np.float64]
Vector = NDArray[np.float64]

#: Tolerance on ``R^T R = I`` and ``det R = 1`` for a matrix to count as a rotation.
ROTATION_TOLERANCE = 1e-6
#: Largest accepted deviation of a quaternion's norm from 1.
QUATERNION_TOLERANCE = 1e-3


class Pose(NamedTuple):
    """A rigid pose as position and quaternion.

    Attributes:
        position: Shape (3,), metres.
        quaternion_xyzw: Unit quaternion ``(x, y, z, w)``, shape (4,), ``w >= 0``.
    """

    position: Vector
    quaternion_xyzw: Vector


def _as_matrix(transform: ArrayLike, field: str) -> Matrix:
    t = np.asarray(transform, dtype=np.float64)
    if t.shape != (4, 4):
        raise InvalidTransformError(f"{field} must be a 4x4 matrix, got shape {t.shape}", field=field)
    return t


def validate_rotation(rotation: ArrayLike, *, field: str = "rotation") -> Matrix:
    """Check that a matrix is a proper rotation.

    Args:
        rotation: Shape (3, 3).
        field: Request field name used in error messages.

    Returns:
        The matrix as float64, shape (3, 3).

    Raises:
        InvalidTransformError: wrong shape, not orthonormal, or ``det != +1`` (a reflection).
    """
    r = np.asarray(rotation, dtype=np.float64)
    if r.shape != (3, 3):
        raise InvalidTransformError(f"{field} must be 3x3, got shape {r.shape}", field=field)
    if not np.all(np.isfinite(r)):
        raise InvalidTransformError(f"{field} must be finite", field=field)
    if not np.allclose(r.T @ r, np.eye(3), atol=ROTATION_TOLERANCE):
        raise InvalidTransformError(f"{field} is not orthonormal (R^T R != I)", field=field)
    if np.linalg.det(r) < 0.0:
        raise InvalidTransformError(f"{field} is a reflection (det R = -1), not a rotation", field=field)
    return r


def validate_transform(transform: ArrayLike, *, field: str = "transform") -> Matrix:
    """Check that a 4x4 matrix is a rigid transform ``[[R, p], [0, 0, 0, 1]]``.

    Raises:
        InvalidTransformError: wrong shape, bad rotation block, or bottom row not ``[0, 0, 0, 1]``.
    """
    t = _as_matrix(transform, field)
    validate_rotation(t[:3, :3], field=field)
    if not np.all(np.isfinite(t[:3, 3])):
        raise InvalidTransformError(f"{field} translation must be finite", field=field)
    if not np.allclose(t[3], [0.0, 0.0, 0.0, 1.0], atol=ROTATION_TOLERANCE):
        raise InvalidTransformError(f"{field} bottom row must be [0, 0, 0, 1]", field=field)
    return t


def make_transform(rotation: ArrayLike, position: ArrayLike) -> Matrix:
    """Assemble ``[[R, p], [0, 1]]`` from a rotation (3, 3) and a position (3,), shape (4, 4)."""
    t = np.eye(4)
    t[:3, :3] = np.asarray(rotation, dtype=np.float64)
    t[:3, 3] = np.asarray(position, dtype=np.float64)
    return t


def compose(*transforms: ArrayLike) -> Matrix:
    """Compose transforms left to right: ``compose(T_AB, T_BC) = T_AC``, shape (4, 4)."""
    out = np.eye(4)
    for i, t in enumerate(transforms):
        out = out @ _as_matrix(t, f"transforms[{i}]")
    return out


def invert(transform: ArrayLike) -> Matrix:
    """Invert a rigid transform in closed form: ``[[R^T, -R^T p], [0, 1]]``, shape (4, 4)."""
    t = _as_matrix(transform, "transform")
    rot_t = t[:3, :3].T
    return make_transform(rot_t, -rot_t @ t[:3, 3])


def transform_points(transform: ArrayLike, points: ArrayLike) -> NDArray[np.float64]:
    """Apply ``T_AB`` to points given in B.

    Args:
        transform: ``T_AB``, shape (4, 4).
        points: Shape (N, 3) in frame B.

    Returns:
        Shape (N, 3) in frame A, stored column by column (Fortran order; ``.T`` of a C-ordered
        (3, N) array). numpy runs an (N, 3) array's elementwise work over its memory order, so
        ``x - c`` or ``x[:, 0]`` then runs over N contiguous values instead of N rows of 3,
        several times faster (``R @ X.T`` likewise).
    """
    t = _as_matrix(transform, "transform")
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2:
        return np.asarray(pts @ t[:3, :3].T + t[:3, 3], dtype=np.float64)
    out = t[:3, :3] @ pts.T
    out += t[:3, 3:4]
    return out.T


def rotation_from_quaternion(quaternion_xyzw: ArrayLike) -> Matrix:
    """Rotation matrix of a unit quaternion ``(x, y, z, w)``.

    Args:
        quaternion_xyzw: Shape (4,); normalised when its norm is within 1e-3 of 1.

    Returns:
        Shape (3, 3).

    Raises:
        InvalidTransformError: wrong shape, not finite, or norm too far from 1.
    """
    q = np.asarray(quaternion_xyzw, dtype=np.float64)
    if q.shape != (4,) or not np.all(np.isfinite(q)):
        raise InvalidTransformError(
            f"quaternion_xyzw must be 4 finite numbers, got {q.tolist()}", field="quaternion_xyzw"
        )
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > QUATERNION_TOLERANCE:
        raise InvalidTransformError(
            f"quaternion_xyzw must be unit (norm {norm:.6g}); normalise it first", field="quaternion_xyzw"
        )
    return np.asarray(Rotation.from_quat(q / norm).as_matrix(), dtype=np.float64)


def quaternion_from_rotation(rotation: ArrayLike, *, validate: bool = True) -> Vector:
    """Unit quaternion ``(x, y, z, w)`` with ``w >= 0`` of a rotation matrix.

    ``scipy.spatial.transform.Rotation`` (its branch on the largest of trace and diagonal is
    accurate for every rotation, 180-degree turns included) in its canonical form: ``w >= 0``, and
    for a half turn (``w = 0``) the first non-zero component positive.

    Args:
        rotation: Shape (3, 3), a proper rotation.
        validate: Check that it is one (skip only for matrices built as rotations).

    Returns:
        Shape (4,).

    Raises:
        InvalidTransformError: ``validate`` and ``rotation`` is not a proper rotation.
    """
    r = validate_rotation(rotation) if validate else np.asarray(rotation, dtype=np.float64)
    # Validated or built as a rotation: scipy's orthogonalisation of the input is not needed.
    quat = Rotation.from_matrix(r, assume_valid=True).as_quat(canonical=True)
    return np.asarray(quat, dtype=np.float64)


def quaternions_from_rotations(rotations: ArrayLike) -> NDArray[np.float64]:
    """:func:`quaternion_from_rotation` of a batch built as rotations, one scipy call for all.

    Args:
        rotations: Shape (n, 3, 3), proper rotations (not checked: matrices the planner built).

    Returns:
        Shape (n, 4), ``(x, y, z, w)`` in the same canonical form.
    """
    r = np.asarray(rotations, dtype=np.float64).reshape(-1, 3, 3)
    return np.asarray(Rotation.from_matrix(r, assume_valid=True).as_quat(canonical=True), dtype=np.float64)


def matrix_from_pose(position: ArrayLike, quaternion_xyzw: ArrayLike) -> Matrix:
    """``[[R(q), p], [0, 1]]`` from a position (3,) and a quaternion ``(x, y, z, w)``, shape (4, 4)."""
    p = np.asarray(position, dtype=np.float64)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InvalidTransformError(f"position must be 3 finite numbers, got {p.tolist()}", field="position")
    return make_transform(rotation_from_quaternion(quaternion_xyzw), p)


def pose_from_matrix(transform: ArrayLike, *, validate: bool = True) -> Pose:
    """Split a rigid transform into position and quaternion ``(x, y, z, w)``.

    Args:
        transform: Shape (4, 4).
        validate: Check that it is a rigid transform (skip only for matrices built as ones).

    Raises:
        InvalidTransformError: ``transform`` is not a rigid transform.
    """
    t = validate_transform(transform) if validate else np.asarray(transform, dtype=np.float64)
    return Pose(t[:3, 3].copy(), quaternion_from_rotation(t[:3, :3], validate=validate))
