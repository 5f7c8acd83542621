"""Closing a parallel gripper's fingers on a cloud: where the pads meet it, its normals there, and what the hand hits.

The steps 1-3 of :mod:`service.planner.rescore`, for one candidate grasp in the TCP frame
(``y`` the closing axis, ``z`` the approach; the hand's boxes of :mod:`service.planner.gripper`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from screwmetric.compiled import compiled
from screwmetric.geometry.se3 import transform_points
from service.planner.contacts import BAND_MIN, BAND_SIGMAS, outer_layer
from service.planner.gripper import Gripper, HandBox, box_corners, hand_boxes
from service.planner.object_cloud import ObjectCloud
from service.planner.types import PlanOptions

Array = NDArray[np.float64]
#: A cloud as its x, y and z columns (:func:`screwmetric.compiled.columns`), the kernels' arguments.
Columns = tuple[NDArray[Any], ...]

#: Points between the fingers a candidate needs to have contacts.
MIN_POINTS = 3
#: Points inside the hand that make a collision (a stray or two is noise the filter left).
COLLISION_POINTS = 3
#: Radius of the cloud's plane fit at a contact, metres.
NORMAL_RADIUS = 0.01
#: Points the plane fit needs; with fewer the contact takes the pad's normal.
NORMAL_POINTS = 5
#: A contact's fitted surface facing farther than this from its pad is an edge the pad presses on, degrees.
EDGE_ANGLE_DEG = 45.0


@dataclass(frozen=True)
class ClosedFingers:
    """The fingers closed on one candidate; ``reason`` set when it cannot grasp.

    Contacts and normals are in the TCP frame from :func:`close_fingers` and in the request frame
    from :func:`with_normals`.
    """

    reason: str | None
    detail: str | None
    opening: float
    contacts: Array  # (2, 3), -y pad first; NaN without contacts
    normals: Array  # (2, 3) inward; NaN without contacts
    anchors: tuple[float, float] = (np.nan, np.nan)  # each side's MIN_POINTS-th outermost point, |y|


def plane_normal(tree: cKDTree, points: Array, at: Array, inward: Array, band: float) -> Array:
    """The unit normal of the cloud's surface at contact ``at``, pointing like the pad's ``inward`` normal.

    The plane is fitted to the points within :data:`NORMAL_RADIUS` of ``at`` that lie within
    ``band`` of it along ``inward`` (the surface the pad touches, not a face around an edge); with
    fewer than :data:`NORMAL_POINTS` of them the contact takes ``inward``.
    """
    near = points[tree.query_ball_point(at, NORMAL_RADIUS)]
    near = near[np.abs((near - at) @ inward) <= band]
    if near.shape[0] < NORMAL_POINTS:
        return inward
    local = near - near.mean(axis=0)
    _, vectors = np.linalg.eigh(local.T @ local)
    normal = vectors[:, 0]
    return normal if normal @ inward >= 0.0 else -normal


@compiled
def _between(
    x: Array, y: Array, z: Array, rot: Array, shift: Array, half_width: float, z_lo: float, z_hi: float, half: float
) -> Array:  # pragma: no cover - compiled
    """The points between the open fingers in the TCP frame, shape (M, 3).

    Each point ``p`` (request frame, by column) is taken to the TCP frame, ``q = R^T (p - t)``,
    and kept when ``|q_x| <= half_width``, ``z_lo <= q_z <= z_hi`` and ``|q_y| < half``.
    """
    out = np.empty((x.shape[0], 3))
    m = 0
    for k in range(x.shape[0]):
        dx, dy, dz = x[k] - shift[0], y[k] - shift[1], z[k] - shift[2]
        qx = rot[0, 0] * dx + rot[1, 0] * dy + rot[2, 0] * dz
        if abs(qx) > half_width:
            continue
        qz = rot[0, 2] * dx + rot[1, 2] * dy + rot[2, 2] * dz
        if qz < z_lo or qz > z_hi:
            continue
        qy = rot[0, 1] * dx + rot[1, 1] * dy + rot[2, 1] * dz
        if abs(qy) < half:
            out[m, 0], out[m, 1], out[m, 2] = qx, qy, qz
            m += 1
    return out[:m]


@compiled
def _group_hits(
    x: Array, y: Array, z: Array, rot: Array, shift: Array, lo: Array, hi: Array, group: NDArray[np.int64], groups: int
) -> NDArray[np.int64]:  # pragma: no cover - compiled
    """Points inside any box of each group, shape (groups,): a point counts once a group.

    Points by column in the request frame, taken to the TCP frame as in :func:`_between`; box
    ``b`` spans ``lo[b]..hi[b]`` in the TCP frame and belongs to ``group[b]``.
    """
    counts = np.zeros(groups, np.int64)
    seen = np.zeros(groups, np.bool_)
    for k in range(x.shape[0]):
        dx, dy, dz = x[k] - shift[0], y[k] - shift[1], z[k] - shift[2]
        q0 = rot[0, 0] * dx + rot[1, 0] * dy + rot[2, 0] * dz
        q1 = rot[0, 1] * dx + rot[1, 1] * dy + rot[2, 1] * dz
        q2 = rot[0, 2] * dx + rot[1, 2] * dy + rot[2, 2] * dz
        seen[:] = False
        for b in range(lo.shape[0]):
            if lo[b, 0] <= q0 <= hi[b, 0] and lo[b, 1] <= q1 <= hi[b, 1] and lo[b, 2] <= q2 <= hi[b, 2]:
                seen[group[b]] = True
        for g in range(groups):
            if seen[g]:
                counts[g] += 1
    return counts


def _hits(cloud: Columns, T_request_tcp: Array, groups: list[tuple[list[HandBox], float]]) -> list[int]:
    """Points of ``cloud`` (request frame, by column) inside each group of hand boxes, each grown by its margin."""
    boxes = [(b, g, margin) for g, (group, margin) in enumerate(groups) for b in group]
    lo = np.array([b.lo - margin for b, _, margin in boxes])
    hi = np.array([b.hi + margin for b, _, margin in boxes])
    group = np.array([g for _, g, _ in boxes], dtype=np.int64)
    rot, shift = np.ascontiguousarray(T_request_tcp[:3, :3]), np.ascontiguousarray(T_request_tcp[:3, 3])
    return [int(v) for v in _group_hits(cloud[0], cloud[1], cloud[2], rot, shift, lo, hi, group, len(groups))]


def close_fingers(
    points: Columns,
    sparse: Columns,
    scene: Columns,
    T_request_tcp: Array,
    gripper: Gripper,
    opts: PlanOptions,
    start: float,
    noise: float | None,
) -> ClosedFingers:
    """Close the fingers of ``T_request_tcp`` from an opening ``start`` (module docstring of rescore, 1 and 3).

    Args:
        points: The object's kept cloud, request frame, as its x, y and z columns, metres.
        sparse: At most :data:`~service.planner.faces.HAND_CHECK_POINTS` of them (the hand's checks).
        scene: The scene's other objects, as columns.
        T_request_tcp: The candidate, shape (4, 4).
        gripper: The hand.
        opts: ``fit_margin`` and ``collision_margin``.
        start: The opening the fingers close from, metres.
        noise: The cloud's depth noise, metres (widens the contacts' layer), or ``None``.

    Returns:
        The contacts in the TCP frame (their normals are :func:`with_normals`' to find).
    """
    g = gripper
    nan = np.full((2, 3), np.nan)
    rot, shift = np.ascontiguousarray(T_request_tcp[:3, :3]), np.ascontiguousarray(T_request_tcp[:3, 3])
    between = _between(
        points[0], points[1], points[2], rot, shift, 0.5 * g.finger_width, -g.finger_depth, g.finger_tip, 0.5 * start
    )
    if between.shape[0] < MIN_POINTS:
        return ClosedFingers(
            "no_contact", f"the fingers close on {between.shape[0]} points of the cloud", start, nan, nan
        )
    band = max(BAND_MIN, BAND_SIGMAS * noise) if noise is not None else BAND_MIN
    contacts = np.empty((2, 3))
    anchors = [np.nan, np.nan]
    for side, sign in ((0, -1.0), (1, 1.0)):
        outward = sign * between[:, 1]
        surface, layer = outer_layer(outward, band)
        anchors[side] = float(np.partition(outward, -MIN_POINTS)[-MIN_POINTS])  # a robust outermost point
        contacts[side] = (between[layer, 0].mean(), sign * surface, between[layer, 2].mean())
    width = float(contacts[1, 1] - contacts[0, 1])
    reach = max(anchors)  # the open fingers must pass outside the outermost points, not the layers' medians
    opening = float(min(start, 2.0 * (reach + g.clearance)))
    left, right = hand_boxes(g, start)[1:]  # where the open fingers come down: matter in both is one wide object
    hand = hand_boxes(g, opening)
    margin = opts.collision_margin
    under_left, under_right, hits = _hits(sparse, T_request_tcp, [([left], 0.0), ([right], 0.0), (hand, margin)])
    if width + opts.fit_margin > g.max_opening or min(under_left, under_right) >= COLLISION_POINTS:
        detail = (
            f"the fingers meet {width:.3f} m apart with matter under both fingers open {start:.3f} m: the object "
            f"is wider here than that ({g.name} opens {g.max_opening:.3f} m, less a {opts.fit_margin:.3f} m margin)"
        )
        return ClosedFingers("too_wide", detail, start, contacts, nan)
    name = "the object"
    if hits < COLLISION_POINTS and scene[0].shape[0]:
        hits, name = _hits(scene, T_request_tcp, [(hand, margin)])[0], "another object"
    if hits >= COLLISION_POINTS:
        detail = f"{hits} points of {name} lie inside the hand open {opening:.3f} m"
        return ClosedFingers("collides", detail, opening, contacts, nan)
    return ClosedFingers(None, None, opening, contacts, nan, (anchors[0], anchors[1]))


def with_normals(c: ClosedFingers, T_request_tcp: Array, tree: cKDTree, points: Array, band: float) -> ClosedFingers:
    """``c`` in the request frame with its contacts' normals (module docstring, 2).

    A side whose fitted surface faces more than :data:`EDGE_ANGLE_DEG` away from its pad is an
    edge or a rim the pad presses on (the top's rim of a can whose far side the camera never
    saw): the contact takes the pad's normal, at the side's :data:`MIN_POINTS`-th outermost point
    (a rim has no layer to take the median of: inside its edge is the face seen edge-on), as a
    flat pad on an edge does.
    """
    rot, shift = T_request_tcp[:3, :3], T_request_tcp[:3, 3]
    local = c.contacts.copy()
    normals = np.empty((2, 3))
    for side, sign in ((0, -1.0), (1, 1.0)):
        pad = -sign * rot[:, 1]  # inward: the -y pad pushes along +y
        normal = plane_normal(tree, points, rot @ local[side] + shift, pad, band)
        if normal @ pad < np.cos(np.radians(EDGE_ANGLE_DEG)):
            normal = pad
            if np.isfinite(c.anchors[side]):
                local[side, 1] = sign * c.anchors[side]
        normals[side] = normal
    return ClosedFingers(c.reason, c.detail, c.opening, local @ rot.T + shift, normals, c.anchors)


def below_support(T_request_tcp: Array, gripper: Gripper, opening: float, obj: ObjectCloud, clearance: float) -> bool:
    """Whether a corner of the hand lies lower than ``clearance`` above the bottom of the object's box."""
    corners = np.concatenate([box_corners(b) for b in hand_boxes(gripper, opening)])
    heights = transform_points(T_request_tcp, corners) @ obj.up
    box = obj.box
    bottom = float(box.center @ obj.up - 0.5 * np.abs(box.rotation.T @ obj.up) @ box.extents)
    return bool(heights.min() < bottom + clearance)
