"""Task screws as lines in Plücker coordinates.

A screw axis (the line about which the object is to be turned) is stored as the Plücker pair
``(l, m)``: ``l`` is the unit direction and ``m = p x l`` the moment of the line for any point
``p`` on it (DESIGN.md section 3). Requests may give either ``(axis, point)`` or ``(l, m)``.

Validation rules (section 3):
    * ``l`` is normalised when ``| ||l|| - 1 | <= 1e-3`` and refused otherwise (zero included);
    * after normalisation ``|l . m| <= 1e-6``, refused otherwise.

A screw motion (pitch ``h``, metres per radian) moves a frame by

    ``T(theta) = exp([S] theta) = [[R(theta), (I - R(theta)) q + h theta l], [0, 1]]``

with ``R(theta)`` the rotation by ``theta`` about ``l`` (right-handed; rotation vector
``theta l``, by ``scipy.spatial.transform.Rotation``) and ``q`` any point on the line
(:func:`screw_transform`, :func:`screw_motion`).

All arrays are float64; lengths in metres.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from screwmetric.errors import InvalidInputError, InvalidScrewError, InvalidTransformError
from screwmetric.geometry.vectors import cross

#: Largest accepted deviation of ``||l||`` from 1 before ``l`` is refused.
UNIT_TOLERANCE = 1e-3
#: Largest accepted ``|l . m|`` (after normalisation) for a Plücker pair to be a line.
ORTHOGONALITY_TOLERANCE = 1e-6

Vector = NDArray[np.float64]


class Screw(NamedTuple):
    """A line in Plücker coordinates.

    Attributes:
        l: Unit direction, shape (3,).
        m: Moment ``p x l`` about the frame's origin, shape (3,), metres.
    """

    l: Vector
    m: Vector

    def as_vector(self) -> Vector:
        """Return the 6-vector ``[l, m]``, shape (6,)."""
        return np.concatenate([self.l, self.m])

    def point(self) -> Vector:
        """Return the point of the line closest to the origin, ``l x m``, shape (3,)."""
        return closest_point_to_origin(self)

    def reversed(self) -> Screw:
        """The same line directed the other way, ``(-l, -m)``: ``exp([S] theta) = exp([-S] (-theta))``."""
        return Screw(-np.asarray(self.l), -np.asarray(self.m))


def _as_vector3(value: ArrayLike, field: str) -> Vector:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidScrewError(f"{field} must be 3 numbers, got {value!r}", field=field) from exc
    if arr.shape != (3,):
        raise InvalidScrewError(f"{field} must be 3 numbers, got shape {arr.shape}", field=field)
    if not np.all(np.isfinite(arr)):
        raise InvalidScrewError(f"{field} must be finite, got {arr.tolist()}", field=field)
    return arr


def normalize_direction(l: ArrayLike, *, field: str = "l") -> Vector:
    """Normalise a screw direction that is already nearly unit.

    Args:
        l: Direction, shape (3,).
        field: Request field name used in error messages.

    Returns:
        ``l / ||l||``, shape (3,).

    Raises:
        InvalidScrewError: ``l`` is not 3 finite numbers or ``| ||l|| - 1 | > 1e-3``.
    """
    vec = _as_vector3(l, field)
    norm = float(np.linalg.norm(vec))
    if abs(norm - 1.0) > UNIT_TOLERANCE:
        raise InvalidScrewError(
            f"{field} must be a unit vector (norm within {UNIT_TOLERANCE} of 1); its norm is "
            f"{norm:.6g}. Normalise the direction before sending it.",
            field=field,
        )
    return vec / norm


def screw_from_plucker(l: ArrayLike, m: ArrayLike) -> Screw:
    """Validate a Plücker pair and return it as a :class:`Screw`.

    Args:
        l: Direction, shape (3,), unit within 1e-3.
        m: Moment, shape (3,), metres.

    Returns:
        The screw with ``l`` normalised.

    Raises:
        InvalidScrewError: ``l`` not unit, or ``|l . m| > 1e-6`` (not a line).
    """
    l_unit = normalize_direction(l, field="l")
    m_vec = _as_vector3(m, "m")
    dot = float(l_unit @ m_vec)
    if abs(dot) > ORTHOGONALITY_TOLERANCE:
        raise InvalidScrewError(
            f"l . m must be 0 for a line (|l . m| <= {ORTHOGONALITY_TOLERANCE}); it is {dot:.3g}. "
            "Compute m as p x l for a point p on the axis, or send {axis, point} instead.",
            field="m",
        )
    return Screw(l_unit, m_vec)


def screw_from_axis_point(axis: ArrayLike, point: ArrayLike) -> Screw:
    """Build the screw of the line through ``point`` along ``axis``.

    Args:
        axis: Direction, shape (3,), unit within 1e-3.
        point: Any point on the line, shape (3,), metres.

    Returns:
        ``Screw(l, point x l)`` with ``l`` normalised.

    Raises:
        InvalidScrewError: ``axis`` zero or not unit, or a value not finite.

    Example:
        >>> s = screw_from_axis_point([0, 1, 0], [0.05, 0.0, -0.1])
        >>> s.m.round(3).tolist()
        [0.1, 0.0, 0.05]
    """
    l_unit = normalize_direction(axis, field="axis")
    p = _as_vector3(point, "point")
    return Screw(l_unit, cross(p, l_unit))


def closest_point_to_origin(screw: Screw) -> Vector:
    """Return the foot of the perpendicular from the origin to the line, ``l x m``, shape (3,)."""
    return np.asarray(cross(screw.l, screw.m), dtype=np.float64)


def screw_to_axis_point(screw: Screw) -> tuple[Vector, Vector]:
    """Return ``(axis, point)`` with ``point`` the line's point closest to the origin."""
    return screw.l.copy(), closest_point_to_origin(screw)


def transform_screw(transform: ArrayLike, screw: Screw) -> Screw:
    """Express a screw given in frame B in frame A.

    With ``T = T_AB = [[R, p], [0, 1]]``: ``l_A = R l_B`` and ``m_A = R m_B + p x (R l_B)``
    (the adjoint of T acting on a zero-pitch twist axis).

    Args:
        transform: ``T_AB``, shape (4, 4), a proper rigid transform.
        screw: The screw in frame B.

    Returns:
        The same line expressed in frame A.

    Raises:
        InvalidTransformError: ``transform`` is not shape (4, 4) with a rotation block.
    """
    t = np.asarray(transform, dtype=np.float64)
    if t.shape != (4, 4):
        raise InvalidTransformError(f"transform must be 4x4, got shape {t.shape}", field="transform")
    rot, pos = t[:3, :3], t[:3, 3]
    l_a = rot @ screw.l
    m_a = rot @ screw.m + cross(pos, l_a)
    return Screw(l_a, m_a)


def distance_point_to_screw(point: ArrayLike, screw: Screw) -> float:
    """Distance from a point to the screw's line, metres.

    Args:
        point: Shape (3,), metres.
        screw: The line.

    Returns:
        ``|| p x l - m ||`` (valid because ``||l|| = 1``).
    """
    p = np.asarray(point, dtype=np.float64)
    return float(np.linalg.norm(cross(p, screw.l) - screw.m))


def _unit_axis(axis: ArrayLike) -> NDArray[np.float64]:
    a = np.asarray(axis, dtype=np.float64)
    norm = float(np.linalg.norm(a)) if a.shape == (3,) else 0.0
    if a.shape != (3,) or not np.all(np.isfinite(a)) or norm < 1e-9:
        raise InvalidInputError(f"axis must be a non-zero 3-vector, got {a.tolist()}", field="axis")
    return a / norm


def rodrigues(axis: ArrayLike, angle: float) -> NDArray[np.float64]:
    """Rotation by ``angle`` (radians, right-handed) about ``axis`` (shape (3,), normalised here).

    Returns:
        ``I + sin(angle) [a] + (1 - cos(angle)) [a]^2`` (Rodrigues' formula), shape (3, 3), as
        the rotation of the rotation vector ``angle * a``.
    """
    return np.asarray(Rotation.from_rotvec(angle * _unit_axis(axis)).as_matrix(), dtype=np.float64)


def screw_transform(axis: ArrayLike, point: ArrayLike, angle: float, pitch: float = 0.0) -> NDArray[np.float64]:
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


def screw_motion(screw: Screw, angle: float, pitch: float = 0.0) -> NDArray[np.float64]:
    """``exp([S] angle)`` of a Plücker line ``screw`` (:func:`screw_transform` through its point)."""
    return screw_transform(screw.l, screw.point(), angle, pitch)
