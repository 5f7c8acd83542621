"""Loads on the simulated object: contents that shift its centre of mass, and a task wrench (issue #14).

An :class:`ObjectLoad` is fixed to the object, in its body frame {B} (PyBullet's base frame: for
boxes and cylinders the geometric centre, which is the body's own centre of mass):

* **contents**: a point mass ``contents_mass`` at ``contents_point`` (a bottle's liquid at one end,
  a tool's heavy head). Its weight ``(0, 0, -m_c g)`` acts at ``T_base,B contents_point`` on every
  physics step, from the moment the load is set: the object stands, is grasped and lifted carrying
  it. (A point weight has no inertia of its own; at the harness's speeds its statics are what count.)
* **the task wrench**: ``force`` (N) at ``force_point`` and a pure ``torque`` (N m), both in {B}, so
  they turn with the object, as a plan's ``load`` does (``service.planner.task.TaskLoad``). They act
  only while :meth:`Scene.engaged_load` is entered, i.e. from when the fingers have closed to the end
  of the task's motion: a mechanism that resists turning, a spring that pushes back.

PyBullet clears external forces after each step, so :meth:`ObjectLoad.apply` is called by
``Scene.step`` before every ``stepSimulation``.

:meth:`ObjectLoad.request_load` is what the harness tells the service: the whole object's mass and
centre of mass and the task wrench, in the request (base) frame at the task's start.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from screwmetric.geometry.se3 import transform_points

Matrix = NDArray[np.float64]
#: Standard gravity, m/s^2 (the scene's is ``-G`` along z).
G = 9.81


def _vec(value: Any) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in np.asarray(value, dtype=np.float64).reshape(3))
    return (x, y, z)


@dataclass(frozen=True)
class ObjectLoad:
    """What an object carries and what the task does to it, in the object's body frame {B}.

    Attributes:
        contents_mass: Point mass carried, kg (>= 0).
        contents_point: Where it sits in {B}, metres, shape (3,).
        force: Task force in {B}, newtons, shape (3,): acts while the load is engaged.
        force_point: Where ``force`` acts in {B}, metres, shape (3,).
        torque: Task torque in {B}, N m, shape (3,): acts while the load is engaged.
    """

    contents_mass: float = 0.0
    contents_point: tuple[float, float, float] = (0.0, 0.0, 0.0)
    force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    force_point: tuple[float, float, float] = (0.0, 0.0, 0.0)
    torque: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @classmethod
    def in_base(
        cls,
        T_base_body: Matrix,
        *,
        contents_mass: float = 0.0,
        contents_at: Any = None,
        force: Any = (0.0, 0.0, 0.0),
        force_at: Any = None,
        torque: Any = (0.0, 0.0, 0.0),
    ) -> ObjectLoad:
        """A load given in the base frame with the object at ``T_base_body`` (4, 4), fixed to {B} from there.

        ``contents_at`` and ``force_at`` are base-frame points (the body origin when ``None``);
        ``force`` and ``torque`` base-frame vectors.
        """
        T_body_base = np.linalg.inv(T_base_body)
        R = T_body_base[:3, :3]
        origin = T_base_body[:3, 3]

        def point(at: Any) -> tuple[float, float, float]:
            where = origin if at is None else np.asarray(at, dtype=np.float64)
            return _vec(transform_points(T_body_base, where.reshape(1, 3))[0])

        return cls(
            float(contents_mass), point(contents_at), _vec(R @ _vec(force)), point(force_at), _vec(R @ _vec(torque))
        )

    @property
    def has_wrench(self) -> bool:
        """Whether the task wrench is non-zero."""
        return bool(np.any(np.asarray(self.force)) or np.any(np.asarray(self.torque)))

    def apply(self, client: int, body: int, T_base_body: Matrix, *, engaged: bool) -> None:
        """Apply the contents' weight (and, when ``engaged``, the task wrench) for the next step."""
        R = T_base_body[:3, :3]
        if self.contents_mass > 0.0:
            at = transform_points(T_base_body, np.asarray([self.contents_point]))[0]
            weight = [0.0, 0.0, -self.contents_mass * G]
            p.applyExternalForce(body, -1, weight, at.tolist(), p.WORLD_FRAME, physicsClientId=client)
        if engaged and self.has_wrench:
            at = transform_points(T_base_body, np.asarray([self.force_point]))[0]
            force = R @ np.asarray(self.force)
            p.applyExternalForce(body, -1, force.tolist(), at.tolist(), p.WORLD_FRAME, physicsClientId=client)
            torque = R @ np.asarray(self.torque)
            p.applyExternalTorque(body, -1, torque.tolist(), p.WORLD_FRAME, physicsClientId=client)

    def request_load(self, T_base_body: Matrix, body_mass: float) -> dict[str, Any]:
        """The plan's ``load`` (base frame = request frame) with the object at ``T_base_body``.

        ``mass = m_b + m_c``; ``com = T (m_c p_c / mass)`` (the body's own centre of mass is the
        origin of {B}); ``force = R f`` at ``point = T p_f``; ``torque = R tau``.
        """
        R = T_base_body[:3, :3]
        mass = float(body_mass) + self.contents_mass
        com_body = self.contents_mass * np.asarray(self.contents_point) / mass if mass > 0 else np.zeros(3)
        out: dict[str, Any] = {
            "mass": mass,
            "com": transform_points(T_base_body, com_body.reshape(1, 3))[0].tolist(),
        }
        if self.has_wrench:
            out["force"] = (R @ np.asarray(self.force)).tolist()
            out["point"] = transform_points(T_base_body, np.asarray([self.force_point]))[0].tolist()
            out["torque"] = (R @ np.asarray(self.torque)).tolist()
        return out
