"""Tasks as screws in the robot base frame, specified on the object's box and the table.

A task is the experimenter's specification ("pivot this box about this bottom edge, 30
degrees"), so it is built on the object's **true** gravity-aligned box, from the simulator's pose
and the object's geometry (:func:`sim_harness.ground_truth.true_object_box`), not on what the
camera saw. The cloud the service gets is noisy and unclean (flying pixels, table bleed, holes:
:mod:`sim_harness.sensor`); a box fitted to it would be inflated by the outliers and the pivot
edge misplaced, i.e. the harness would be doing perception, and a perception different from the
service's, before the service does its own. The task is the same for our planner and for the
baseline, and whatever the service makes of the cloud is the service's to get right. The box is
the planner's kind (:func:`screwmetric.geometry.obb.gravity_aligned_box`: axis 0 the longer
footprint side, axis 2 up, its bottom on the table top); :func:`make_task_from_points` still
builds one from a cloud (:func:`object_box`) for callers that only have points.

Tasks (angles are the commanded turn about the screw):

* ``pivot``: about a bottom edge at one end of the box's long footprint axis, along the narrow
  axis (perpendicular to the faces the fingers touch), in the direction that lifts the centre of
  mass; the edge's two ends are environment contacts (normal +z)
  (:func:`screwmetric.geometry.pivot.pivot_edge` of face 0 or 1). 30 degrees, no lift.
* ``pour``: about the long horizontal axis through a point 2 cm above the top centre. The object
  is lifted 5 cm first, then turned 90 degrees.
* ``screw``: about the vertical axis through the box centre; lifted 3 cm, then turned 90 degrees.
* ``random``: the paper's protocol, a direction uniform on the sphere through a point uniform in
  a 0.2 m cube around the box centre; 60 degrees after a 5 cm lift when executed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.obb import OrientedBox, gravity_aligned_box
from screwmetric.geometry.pivot import pivot_edge

Array = NDArray[np.float64]
TaskName = Literal["pivot", "pour", "screw", "random", "pour_heavy", "screw_resist", "pivot_wall"]
TASKS: tuple[TaskName, ...] = ("pivot", "pour", "screw", "random")


@dataclass(frozen=True)
class Task:
    """A task screw with its motion, in the base frame.

    Attributes:
        name: ``pivot``, ``pour``, ``screw`` or ``random``, or a loaded task of
            :mod:`sim_harness.loaded_tasks` (one of those with a load).
        axis: Unit direction of the screw, shape (3,).
        point: A point on the screw, shape (3,), metres.
        angle: Commanded turn about the screw, radians (right-handed about ``axis``).
        lift: Straight lift (+z) before the turn, metres (the screw is lifted with the object).
        env_points: Environment contacts (pivot edge ends), shape (K, 3), metres.
        env_normals: Their inward normals, shape (K, 3).
        box: The gravity-aligned box the task was built on (the object's true box in the study).
    """

    name: TaskName
    axis: Array
    point: Array
    angle: float
    lift: float
    env_points: Array = field(default_factory=lambda: np.zeros((0, 3)))
    env_normals: Array = field(default_factory=lambda: np.zeros((0, 3)))
    box: OrientedBox | None = None

    @property
    def env_contacts(self) -> list[tuple[Array, Array]]:
        """``(point, normal)`` pairs as the client takes them."""
        return list(zip(self.env_points, self.env_normals, strict=True))

    def lifted_point(self) -> Array:
        """The screw's point after the lift, metres."""
        return np.asarray(self.point + np.array([0.0, 0.0, self.lift]), dtype=np.float64)


def object_box(points: ArrayLike, table_z: float = 0.0) -> OrientedBox:
    """The cloud's gravity-aligned box, its bottom extended down to the table top at ``table_z``.

    Args:
        points: The object's cloud in the base frame, shape (N, 3), metres (z up).
        table_z: Height of the table top, metres.
    """
    box = gravity_aligned_box(points)
    top = box.center[2] + box.extents[2] / 2
    bottom = min(box.center[2] - box.extents[2] / 2, top - 1e-3)
    bottom = min(bottom, table_z) if bottom - table_z < 0.02 else bottom
    center = box.center.copy()
    center[2] = (top + bottom) / 2
    extents = box.extents.copy()
    extents[2] = top - bottom
    return OrientedBox(center, box.rotation, extents)


def make_task(
    name: str,
    box: OrientedBox,
    *,
    rng: np.random.Generator | None = None,
    side: int | None = None,
) -> Task:
    """Build task ``name`` on an object's gravity-aligned box.

    Args:
        name: ``pivot``, ``pour``, ``screw`` or ``random``.
        box: The object's box in the base frame (column 0 of ``rotation`` the longer footprint
            side, column 2 up, extents in metres, the bottom on the table), e.g.
            :func:`~sim_harness.ground_truth.true_object_box`.
        rng: Generator for ``random`` (required there).
        side: Which end of the long axis the pivot edge is at (+1 or -1); by default the end
            nearer the robot's base (the origin), where the arm can follow the turn.

    Raises:
        InvalidInputError: an unknown task, or ``random`` without a generator.
    """
    long_axis, _, up = box.rotation.T
    half = box.extents / 2
    if name == "pivot":
        if side is None:
            side = -1 if float(long_axis[:2] @ box.center[:2]) > 0 else 1
        pivot = pivot_edge(box, 0 if side > 0 else 1)
        angle, lift = np.deg2rad(30.0), 0.0
        return Task("pivot", pivot.axis, pivot.edge_mid, angle, lift, pivot.env_points, pivot.env_normals, box)
    if name == "pour":
        return Task("pour", long_axis, box.center + up * (half[2] + 0.02), np.deg2rad(90.0), 0.05, box=box)
    if name == "screw":
        return Task("screw", up.copy(), box.center.copy(), np.deg2rad(90.0), 0.03, box=box)
    if name == "random":
        if rng is None:
            raise InvalidInputError("a random task needs a generator", field="rng")
        d = rng.normal(size=3)
        point = box.center + rng.uniform(-0.1, 0.1, 3)
        return Task("random", d / np.linalg.norm(d), point, np.deg2rad(60.0), 0.05, box=box)
    raise InvalidInputError(f"unknown task {name!r}; use one of {', '.join(TASKS)}", field="tasks")


def make_task_from_points(
    name: str,
    points: ArrayLike,
    *,
    table_z: float = 0.0,
    rng: np.random.Generator | None = None,
    side: int | None = None,
) -> Task:
    """Build task ``name`` on the box of an object's cloud (:func:`object_box`); see :func:`make_task`.

    Args:
        name: ``pivot``, ``pour``, ``screw`` or ``random``.
        points: The object's cloud in the base frame, shape (N, 3), metres.
        table_z: Height of the table top, metres.
        rng: Generator for ``random`` (required there).
        side: Which end of the long axis the pivot edge is at (+1 or -1).
    """
    return make_task(name, object_box(points, table_z), rng=rng, side=side)


def turned_angle(R_start: ArrayLike, R_end: ArrayLike, axis: ArrayLike) -> float:
    """How far an object turned about ``axis`` between two orientations, radians (signed).

    The rotation ``R_end R_start^T`` (base frame) is written as a rotation vector; its component
    along the unit ``axis`` is the turn about it.

    Args:
        R_start: Orientation before, shape (3, 3).
        R_end: Orientation after, shape (3, 3).
        axis: Unit direction, shape (3,).
    """
    R = np.asarray(R_end, dtype=np.float64) @ np.asarray(R_start, dtype=np.float64).T
    cos = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    angle = float(np.arccos(cos))
    if angle < 1e-9:
        return 0.0
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if np.linalg.norm(w) < 1e-9:  # a half turn: the axis is the eigenvector of eigenvalue 1
        vals, vecs = np.linalg.eigh((R + R.T) / 2)
        w = vecs[:, int(np.argmax(vals))]
        w = w / np.linalg.norm(w) * angle
    else:
        w = w / np.linalg.norm(w) * angle
    return float(w @ np.asarray(axis, dtype=np.float64))
