"""Inputs of the task-dependent grasp metric: parameters and one grasp instance.

Everything is expressed in the object frame {O} (DESIGN.md section 2): origin at the box centre,
``z`` up. Units: metres, newtons, kilograms, N m/s^2 for gravity.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from screwmetric.errors import InvalidInputError, InvalidMetricParamsError
from screwmetric.geometry.screw import UNIT_TOLERANCE, normalize_direction

Array = NDArray[np.float64]


@dataclass(frozen=True)
class MetricParams:
    """Physical parameters of the SOCP (DESIGN.md section 4), with the design's defaults.

    Attributes:
        mu: Finger friction coefficient (Coulomb), > 0. Default 0.3.
        mu_env: Friction coefficient of environment point contacts, > 0. Default 0.4.
        e_r: Soft-finger torsion radius, metres, > 0: the torsion about the contact normal is
            bounded through ``||(a, b, tau / e_r)|| <= mu f``. Default 0.01 m.
        f_max: Largest normal force of one finger, newtons, > 0. Default 30 N.
        mass: Object mass, kilograms, >= 0. Default 0.5 kg.
        gravity: Gravity acceleration in {O}, m/s^2, shape (3,). Default ``(0, 0, -9.81)``.
        com: Centre of mass in {O}, metres, shape (3,). Default the box centre ``(0, 0, 0)``.
        external_force: A task load: the force the world applies to the object during the task
            (a resisting mechanism, a wall, shifting contents), N, in {O}, shape (3,). Default none.
        external_torque: The load's moment about {O}'s origin (``p x F`` of a force at ``p`` plus
            any pure torque, e.g. ``-tau_r l`` of a screw that resists turning), N m, in {O}.
            Default none.
    """

    mu: float = 0.3
    mu_env: float = 0.4
    e_r: float = 0.01
    f_max: float = 30.0
    mass: float = 0.5
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    com: tuple[float, float, float] = field(default=(0.0, 0.0, 0.0))
    external_force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    external_torque: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ("mu", "mu_env", "e_r", "f_max"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise InvalidMetricParamsError(f"{name} must be a finite number > 0, got {value!r}", field=name)
        if not (np.isfinite(self.mass) and self.mass >= 0):
            raise InvalidMetricParamsError(f"mass must be a finite number >= 0 kg, got {self.mass!r}", field="mass")
        for name in ("gravity", "com", "external_force", "external_torque"):
            vec = np.asarray(getattr(self, name), dtype=np.float64)
            if vec.shape != (3,) or not np.all(np.isfinite(vec)):
                raise InvalidMetricParamsError(
                    f"{name} must be 3 finite numbers, got {getattr(self, name)!r}", field=name
                )
            object.__setattr__(self, name, tuple(float(v) for v in vec))

    @property
    def weight(self) -> Array:
        """The gravity force ``M g`` in {O}, newtons, shape (3,)."""
        return self.mass * np.asarray(self.gravity)

    @property
    def load_force(self) -> Array:
        """Every force on the object but the contacts': ``M g + F_ext``, N, shape (3,)."""
        return np.asarray(self.weight + np.asarray(self.external_force), dtype=np.float64)

    @property
    def load_moment(self) -> Array:
        """Their moment about {O}'s origin: ``com x M g + tau_ext``, N m, shape (3,)."""
        return np.asarray(
            np.cross(np.asarray(self.com), self.weight) + np.asarray(self.external_torque), dtype=np.float64
        )

    def with_updates(self, **changes: Any) -> MetricParams:
        """Return a copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form of the parameters."""
        return {
            "mu": self.mu,
            "mu_env": self.mu_env,
            "e_r": self.e_r,
            "f_max": self.f_max,
            "mass": self.mass,
            "gravity": list(self.gravity),
            "com": list(self.com),
            "external_force": list(self.external_force),
            "external_torque": list(self.external_torque),
        }


class GraspInstance(NamedTuple):
    """One grasp to evaluate, in {O}.

    Attributes:
        contacts: Finger contact points ``c_1, c_2``, shape (2, 3), metres.
        normals: Inward unit contact normals ``n_1, n_2`` (pointing into the object), shape (2, 3).
        direction: Unit task direction ``l``, shape (3,).
        env_points: Environment contact points ``e_k``, shape (K, 3), metres (K may be 0).
        env_normals: Inward unit normals ``v_k`` of the environment contacts, shape (K, 3).
    """

    contacts: Array
    normals: Array
    direction: Array
    env_points: Array
    env_normals: Array

    @property
    def n_env(self) -> int:
        """Number of environment contacts K."""
        return int(self.env_points.shape[0])


def _points(values: ArrayLike | Sequence[ArrayLike], field_name: str, count: int | None) -> Array:
    """``values`` as a finite (K, 3) array (K = ``count`` when given); empty input gives (0, 3)."""
    try:
        arr = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{field_name} must be rows of 3 numbers", field=field_name) from exc
    if arr.size == 0:
        arr = np.zeros((0, 3))
    if arr.ndim != 2 or arr.shape[1] != 3 or (count is not None and arr.shape[0] != count):
        rows = "" if count is None else f"{count} "
        raise InvalidInputError(
            f"{field_name} must be {rows}rows of 3 numbers, got shape {arr.shape}", field=field_name
        )
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{field_name} must be finite", field=field_name)
    return arr


def _unit_rows(values: ArrayLike | Sequence[ArrayLike], field_name: str, count: int | None) -> Array:
    """:func:`_points`, then each row normalised if its norm is within 1e-3 of 1 (refused otherwise)."""
    arr = _points(values, field_name, count)
    norms = np.linalg.norm(arr, axis=1)
    if np.any(np.abs(norms - 1.0) > UNIT_TOLERANCE):
        raise InvalidInputError(
            f"{field_name} must be unit vectors (norm within {UNIT_TOLERANCE} of 1), got norms "
            f"{np.round(norms, 6).tolist()}",
            field=field_name,
        )
    return arr / norms[:, None] if arr.size else arr


def make_instance(
    c1: ArrayLike,
    n1: ArrayLike,
    c2: ArrayLike,
    n2: ArrayLike,
    l: ArrayLike,
    env_points: ArrayLike | None = None,
    env_normals: ArrayLike | None = None,
) -> GraspInstance:
    """Validate and assemble a grasp instance.

    Args:
        c1: Finger 1 contact in {O}, shape (3,), metres.
        n1: Inward unit normal at ``c1``, shape (3,).
        c2: Finger 2 contact in {O}, shape (3,), metres.
        n2: Inward unit normal at ``c2``, shape (3,).
        l: Unit task direction in {O}, shape (3,).
        env_points: Environment contact points, shape (K, 3), or ``None``.
        env_normals: Their inward unit normals, shape (K, 3), or ``None``.

    Returns:
        The instance with all directions normalised.

    Raises:
        InvalidInputError: a shape is wrong, a value not finite or a direction not unit.
        InvalidScrewError: ``l`` is not unit.
    """
    contacts = _points([c1, c2], "contacts", 2)
    normals = _unit_rows([n1, n2], "normals", 2)
    direction = normalize_direction(l, field="l")
    env_p = _points(env_points if env_points is not None else np.zeros((0, 3)), "env.point", None)
    env_n = _unit_rows(env_normals if env_normals is not None else np.zeros((0, 3)), "env.normal", env_p.shape[0])
    return GraspInstance(contacts, normals, direction, env_p, env_n)


def tangent_basis(normals: Array) -> tuple[Array, Array]:
    """Two unit tangents that make ``(t1, t2, n)`` a right-handed orthonormal frame.

    Branch-free construction of Duff et al., "Building an orthonormal basis, revisited" (JCGT
    2017), vectorised over leading axes. The friction cones are round, so the metric does not
    depend on which tangents are chosen.

    Args:
        normals: Unit vectors, shape (..., 3).

    Returns:
        ``(t1, t2)``, each of shape (..., 3), with ``t1 x t2 = n``.
    """
    n = np.asarray(normals, dtype=np.float64)
    x, y, z = n[..., 0], n[..., 1], n[..., 2]
    sign = np.where(z >= 0.0, 1.0, -1.0)
    a = -1.0 / (sign + z)
    b = x * y * a
    t1 = np.stack([1.0 + sign * x * x * a, sign * b, -sign * x], axis=-1)
    t2 = np.stack([b, sign + y * y * a, -y], axis=-1)
    return t1, t2
