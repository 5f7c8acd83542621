"""Pose interpolation and screw motions as lists of 4x4 transforms (numpy and scipy).

A screw motion ``T(theta) = exp([S] theta)`` is
:func:`screwmetric.geometry.screw.screw_transform`. Applied on the left of a pose ``T0`` (both in
the base frame), the moved pose is ``T(theta) @ T0``: the frame turns about the fixed world line,
not about its own origin.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation, Slerp

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.screw import screw_transform
from screwmetric.geometry.se3 import validate_transform

Matrix = NDArray[np.float64]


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


def interpolate_poses(T_start: ArrayLike, T_end: ArrayLike, steps: int) -> list[Matrix]:
    """A straight Cartesian path: positions linearly, orientations by slerp (along the shorter arc).

    The orientation at fraction ``s`` is ``R_start exp(s log(R_start^T R_end))``
    (``scipy.spatial.transform.Slerp``): a constant-speed turn about one fixed axis.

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
    fractions = np.arange(steps + 1) / steps
    rotations = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([a[:3, :3], b[:3, :3]])))(fractions).as_matrix()
    poses = np.tile(np.eye(4), (steps + 1, 1, 1))
    poses[:, :3, :3] = rotations
    poses[:, :3, 3] = (1.0 - fractions)[:, None] * a[:3, 3] + fractions[:, None] * b[:3, 3]
    return [pose.copy() for pose in poses]


def rotation_angle(R_a: ArrayLike, R_b: ArrayLike) -> float:
    """Angle of the relative rotation ``R_a^T R_b``, radians in [0, pi]."""
    rel = np.asarray(R_a, dtype=np.float64).T @ np.asarray(R_b, dtype=np.float64)
    return float(np.arccos(np.clip((np.trace(rel) - 1.0) / 2.0, -1.0, 1.0)))


#: A straight move has one IK waypoint per this much travel ...
LINE_STEP_M = 0.005
#: ... or per this much turn, radians, whichever gives more.
LINE_STEP_RAD = math.radians(3.0)


def line_poses(T_start: ArrayLike, T_end: ArrayLike, steps: int | None = None) -> list[Matrix]:
    """The waypoints of a straight move from ``T_start`` to ``T_end``, the start left out.

    ``steps`` defaults to one per :data:`LINE_STEP_M` of travel or :data:`LINE_STEP_RAD` of turn
    (at least 2): what the robot's ``move_linear`` drives through, and what a feasibility check
    must walk to promise the move.
    """
    if steps is None:
        a, b = np.asarray(T_start, dtype=np.float64), np.asarray(T_end, dtype=np.float64)
        distance = float(np.linalg.norm(b[:3, 3] - a[:3, 3]))
        angle = rotation_angle(a[:3, :3], b[:3, :3])
        steps = max(2, math.ceil(distance / LINE_STEP_M), math.ceil(angle / LINE_STEP_RAD))
    return interpolate_poses(T_start, T_end, steps)[1:]
