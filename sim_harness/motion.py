"""Pose interpolation and screw motions as lists of 4x4 transforms (pure numpy).

A screw motion about the line through ``point`` along the unit ``axis`` with ``pitch`` (metres of
translation along the axis per radian of rotation) moves a frame by

    ``T(theta) = exp([S] theta) = [[R(theta), (I - R(theta)) q + pitch * theta * axis], [0, 1]]``

where ``R(theta)`` is the rotation by ``theta`` about ``axis`` (Rodrigues' formula) and ``q`` any
point on the line. Applied on the left of a pose ``T0`` (both in the base frame), the moved pose is
``T(theta) @ T0``: the frame turns about the fixed world line, not about its own origin.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.se3 import quaternion_from_rotation, rotation_from_quaternion, validate_transform

Matrix = NDArray[np.float64]


def skew(vector: ArrayLike) -> Matrix:
    """The cross-product matrix ``[v]`` of a 3-vector, so that ``[v] @ w = v x w``, shape (3, 3)."""
    x, y, z = np.asarray(vector, dtype=np.float64)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _unit_axis(axis: ArrayLike) -> NDArray[np.float64]:
    a = np.asarray(axis, dtype=np.float64)
    norm = float(np.linalg.norm(a)) if a.shape == (3,) else 0.0
    if a.shape != (3,) or not np.all(np.isfinite(a)) or norm < 1e-9:
        raise InvalidInputError(f"axis must be a non-zero 3-vector, got {a.tolist()}", field="axis")
    return a / norm


def rodrigues(axis: ArrayLike, angle: float) -> Matrix:
    """Rotation by ``angle`` (radians, right-handed) about ``axis`` (shape (3,), normalised here).

    Returns:
        ``I + sin(angle) [a] + (1 - cos(angle)) [a]^2``, shape (3, 3).
    """
    k = skew(_unit_axis(axis))
    return np.asarray(np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k), dtype=np.float64)


def screw_transform(axis: ArrayLike, point: ArrayLike, angle: float, pitch: float = 0.0) -> Matrix:
    """The rigid motion ``exp([S] angle)`` of a screw in the base frame, shape (4, 4).

    Args:
        axis: Direction of the screw line, shape (3,) (normalised here).
        point: Any point on the line, shape (3,), metres, base frame.
        angle: Rotation about the line, radians (right-handed about ``axis``).
        pitch: Translation along ``axis`` per radian, metres/radian (0 for a pure rotation).
    """
    a = _unit_axis(axis)
    q = np.asarray(point, dtype=np.float64)
    if q.shape != (3,) or not np.all(np.isfinite(q)):
        raise InvalidInputError(f"point must be 3 finite numbers, got {q.tolist()}", field="point")
    r = rodrigues(a, angle)
    t = np.eye(4)
    t[:3, :3] = r
    t[:3, 3] = (np.eye(3) - r) @ q + pitch * angle * a
    return t


def screw_motion_poses(
    T0: ArrayLike, axis: ArrayLike, point: ArrayLike, angle: float, pitch: float = 0.0, steps: int = 20
) -> list[Matrix]:
    """Poses of a frame moved along a screw: ``T(theta_i) @ T0`` for ``theta_i = angle * i / steps``.

    Args:
        T0: Start pose in the base frame (e.g. ``T_base,TCP`` of a grasp), shape (4, 4).
        axis: Screw direction, shape (3,), base frame (normalised here).
        point: A point on the screw line, shape (3,), metres, base frame.
        angle: Total rotation, radians (may be negative).
        pitch: Translation along the axis per radian, metres/radian.
        steps: Number of increments; ``steps + 1`` poses are returned, the first equal to ``T0``.

    Returns:
        ``steps + 1`` rigid transforms, each shape (4, 4), from ``T0`` to ``exp([S] angle) @ T0``.

    Raises:
        InvalidInputError: ``steps < 1``, a bad axis or point.
        InvalidTransformError: ``T0`` is not a rigid transform.
    """
    t0 = validate_transform(T0, field="T0")
    if steps < 1:
        raise InvalidInputError(f"steps must be at least 1, got {steps}", field="steps")
    return [screw_transform(axis, point, angle * i / steps, pitch) @ t0 for i in range(steps + 1)]


def slerp(q0: ArrayLike, q1: ArrayLike, s: float) -> NDArray[np.float64]:
    """Spherical linear interpolation of unit quaternions ``(x, y, z, w)`` along the shorter arc.

    Args:
        q0: Start quaternion, shape (4,).
        q1: End quaternion, shape (4,).
        s: Fraction in [0, 1].

    Returns:
        Unit quaternion, shape (4,).
    """
    a = np.asarray(q0, dtype=np.float64)
    b = np.asarray(q1, dtype=np.float64)
    dot = float(a @ b)
    if dot < 0.0:
        b, dot = -b, -dot
    if dot > 0.9995:
        out = a + s * (b - a)
    else:
        theta = np.arccos(dot)
        out = (np.sin((1.0 - s) * theta) * a + np.sin(s * theta) * b) / np.sin(theta)
    return np.asarray(out / np.linalg.norm(out), dtype=np.float64)


def interpolate_poses(T_start: ArrayLike, T_end: ArrayLike, steps: int) -> list[Matrix]:
    """A straight Cartesian path: positions linearly, orientations by slerp.

    Args:
        T_start: Start pose, shape (4, 4), base frame.
        T_end: End pose, shape (4, 4), base frame.
        steps: Number of increments; ``steps + 1`` poses from ``T_start`` to ``T_end`` are returned.

    Returns:
        Rigid transforms, each shape (4, 4).
    """
    a = validate_transform(T_start, field="T_start")
    b = validate_transform(T_end, field="T_end")
    if steps < 1:
        raise InvalidInputError(f"steps must be at least 1, got {steps}", field="steps")
    qa = quaternion_from_rotation(a[:3, :3], validate=False)
    qb = quaternion_from_rotation(b[:3, :3], validate=False)
    poses: list[Matrix] = []
    for i in range(steps + 1):
        s = i / steps
        t = np.eye(4)
        t[:3, :3] = rotation_from_quaternion(slerp(qa, qb, s))
        t[:3, 3] = (1.0 - s) * a[:3, 3] + s * b[:3, 3]
        poses.append(t)
    return poses


def rotation_angle(R_a: ArrayLike, R_b: ArrayLike) -> float:
    """Angle of the relative rotation ``R_a^T R_b``, radians in [0, pi]."""
    rel = np.asarray(R_a, dtype=np.float64).T @ np.asarray(R_b, dtype=np.float64)
    return float(np.arccos(np.clip((np.trace(rel) - 1.0) / 2.0, -1.0, 1.0)))
