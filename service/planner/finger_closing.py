"""Closing a parallel gripper's fingers on a cloud: where the pads meet it, its normals there, and what the hand hits.

The steps 1-3 of :mod:`service.planner.rescore`, for a batch of candidate grasps in the TCP frame
(``y`` the closing axis, ``z`` the approach; the hand's boxes of :mod:`service.planner.gripper`).
Every step runs on all the candidates at once: the passes over the cloud are compiled loops over
candidates and points (:func:`_close_sides`, :func:`_group_hits`), the normals one k-d tree query
and one batched eigendecomposition, so a candidate costs its arithmetic, not a round of Python
calls (``bench/score_cost.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from screwmetric.compiled import compiled
from service.planner.contacts import outer_surface
from service.planner.gripper import Gripper, hand_bounds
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
    """The fingers closed on K candidates; ``reasons[k]`` set where candidate k cannot grasp.

    Contacts and normals are in the TCP frame from :func:`close_fingers` (normals NaN) and in the
    request frame from :func:`with_normals`.

    Attributes:
        reasons: Per candidate ``None`` or ``no_contact``, ``too_wide``, ``collides``,
            ``below_support``.
        details: One line for people per failing candidate, else ``None``.
        openings: How far each candidate opens before closing, shape (K,), metres.
        contacts: Shape (K, 2, 3), the ``-y`` pad first; NaN without contacts.
        normals: Inward unit normals, shape (K, 2, 3); NaN without contacts or not yet fitted.
        anchors: Each side's :data:`MIN_POINTS`-th outermost point, ``|y|``, shape (K, 2) (NaN
            without contacts).
    """

    reasons: tuple[str | None, ...]
    details: tuple[str | None, ...]
    openings: Array
    contacts: Array
    normals: Array
    anchors: Array

    def failing(self, which: NDArray[np.bool_], reason: str, detail: str) -> ClosedFingers:
        """These candidates, with ``which`` (shape (K,)) of the graspable ones failing ``reason``."""
        hit = [bool(w) and r is None for w, r in zip(which, self.reasons, strict=True)]
        reasons = tuple(reason if h else r for h, r in zip(hit, self.reasons, strict=True))
        details = tuple(detail if h else d for h, d in zip(hit, self.details, strict=True))
        return ClosedFingers(reasons, details, self.openings, self.contacts, self.normals, self.anchors)


def surface_normals(tree: cKDTree, points: Array, at: Array, inward: Array, band: float) -> Array:
    """Unit normals of the cloud's surface at points ``at``, each pointing like its pad's ``inward`` normal.

    At each contact the plane is fitted to the points within :data:`NORMAL_RADIUS` of it that lie
    within ``band`` of it along ``inward`` (the surface the pad touches, not a face around an
    edge): its normal is the smallest principal axis of their covariance. With fewer than
    :data:`NORMAL_POINTS` of them the contact takes ``inward``.

    Args:
        tree: A k-d tree of ``points``.
        points: The cloud, shape (N, 3), metres.
        at: The contacts, shape (M, 3), metres.
        inward: The pads' inward unit normals, shape (M, 3).
        band: The layer's depth, metres.

    Returns:
        Shape (M, 3).
    """
    m = at.shape[0]
    if m == 0:
        return np.zeros((0, 3))
    near = tree.query_ball_point(at, NORMAL_RADIUS, return_sorted=True)
    counts = np.fromiter((len(idx) for idx in near), dtype=np.int64, count=m)
    flat = np.concatenate([np.asarray(idx, dtype=np.int64) for idx in near])
    query = np.repeat(np.arange(m), counts)
    keep = np.abs(np.einsum("ij,ij->i", points[flat] - at[query], inward[query])) <= band
    flat, query = flat[keep], query[keep]
    counts = np.bincount(query, minlength=m)
    fitted = counts >= NORMAL_POINTS
    normals = np.array(inward, dtype=np.float64, copy=True)
    if not fitted.any():
        return normals
    sums = np.stack([np.bincount(query, points[flat, j], minlength=m) for j in range(3)], axis=1)
    local = points[flat] - (sums / np.maximum(counts, 1)[:, None])[query]
    cov = np.empty((m, 3, 3))
    for a in range(3):
        for b in range(a, 3):
            cov[:, a, b] = cov[:, b, a] = np.bincount(query, local[:, a] * local[:, b], minlength=m)
    _, vectors = np.linalg.eigh(cov[fitted])
    fit = vectors[:, :, 0]
    flip = np.einsum("ij,ij->i", fit, inward[fitted]) < 0.0
    fit[flip] *= -1.0
    normals[fitted] = fit
    return normals


@compiled
def _close_sides(
    x: Array,
    y: Array,
    z: Array,
    rots: Array,
    shifts: Array,
    half_width: float,
    z_lo: float,
    z_hi: float,
    halves: Array,
    band: float,
) -> tuple[NDArray[np.int64], Array, Array]:  # pragma: no cover - compiled
    """Each candidate's points between its open fingers and where each pad meets them.

    Each point ``p`` (request frame, by column) is taken to candidate k's TCP frame,
    ``q = R_k^T (p - t_k)``, and lies between the fingers when ``|q_x| <= half_width``,
    ``z_lo <= q_z <= z_hi`` and ``|q_y| < halves[k]``. With at least :data:`MIN_POINTS` of
    them, each side (``-y`` first) ranks them by ``o = -+q_y`` (one sort of ``q_y`` serves both):
    its surface and layer are :func:`~service.planner.contacts.outer_surface`'s, the contact
    ``(mean q_x, -+surface, mean q_z)`` over the layer, the anchor the :data:`MIN_POINTS`-th
    largest ``o``.

    Returns:
        ``(between, contacts, anchors)``: points between the fingers, shape (K,); contacts in the
        TCP frames, shape (K, 2, 3); anchors, shape (K, 2); NaN for fewer than MIN_POINTS points.
    """
    k_count = rots.shape[0]
    between = np.zeros(k_count, np.int64)
    contacts = np.full((k_count, 2, 3), np.nan)
    anchors = np.full((k_count, 2), np.nan)
    qx, qy, qz = np.empty(x.shape[0]), np.empty(x.shape[0]), np.empty(x.shape[0])
    for c in range(k_count):
        rot, shift, half = rots[c], shifts[c], halves[c]
        m = 0
        for k in range(x.shape[0]):
            dx, dy, dz = x[k] - shift[0], y[k] - shift[1], z[k] - shift[2]
            px = rot[0, 0] * dx + rot[1, 0] * dy + rot[2, 0] * dz
            if abs(px) > half_width:
                continue
            pz = rot[0, 2] * dx + rot[1, 2] * dy + rot[2, 2] * dz
            if pz < z_lo or pz > z_hi:
                continue
            py = rot[0, 1] * dx + rot[1, 1] * dy + rot[2, 1] * dz
            if abs(py) < half:
                qx[m], qy[m], qz[m] = px, py, pz
                m += 1
        between[c] = m
        if m < MIN_POINTS:
            continue
        ascending = np.sort(qy[:m])  # the +y pad's outward distances; the -y pad's are their negatives
        for side in range(2):
            sign = -1.0 if side == 0 else 1.0
            ordered = ascending if side == 1 else -ascending[::-1]
            surface, floor = outer_surface(ordered, band)
            anchors[c, side] = ordered[m - MIN_POINTS]
            sum_x, sum_z, size = 0.0, 0.0, 0
            for k in range(m):
                if sign * qy[k] >= floor:
                    sum_x += qx[k]
                    sum_z += qz[k]
                    size += 1
            contacts[c, side, 0] = sum_x / size
            contacts[c, side, 1] = sign * surface
            contacts[c, side, 2] = sum_z / size
    return between, contacts, anchors


@compiled
def _group_hits(
    x: Array,
    y: Array,
    z: Array,
    rots: Array,
    shifts: Array,
    lo: Array,
    hi: Array,
    group: NDArray[np.int64],
    groups: int,
) -> NDArray[np.int64]:  # pragma: no cover - compiled
    """Points inside any box of each group, per candidate, shape (K, groups): a point counts once a group.

    Points by column in the request frame, taken to candidate k's TCP frame as in
    :func:`_close_sides`; its box ``b`` spans ``lo[k, b]..hi[k, b]`` there and belongs to
    ``group[b]``.
    """
    counts = np.zeros((rots.shape[0], groups), np.int64)
    seen = np.zeros(groups, np.bool_)
    for c in range(rots.shape[0]):
        rot, shift = rots[c], shifts[c]
        # the boxes' union: most points lie outside it, and are dropped after one or two coordinates
        z_lo, z_hi = lo[c, :, 2].min(), hi[c, :, 2].max()
        x_lo, x_hi = lo[c, :, 0].min(), hi[c, :, 0].max()
        y_lo, y_hi = lo[c, :, 1].min(), hi[c, :, 1].max()
        for k in range(x.shape[0]):
            dx, dy, dz = x[k] - shift[0], y[k] - shift[1], z[k] - shift[2]
            q2 = rot[0, 2] * dx + rot[1, 2] * dy + rot[2, 2] * dz
            if q2 < z_lo or q2 > z_hi:
                continue
            q0 = rot[0, 0] * dx + rot[1, 0] * dy + rot[2, 0] * dz
            if q0 < x_lo or q0 > x_hi:
                continue
            q1 = rot[0, 1] * dx + rot[1, 1] * dy + rot[2, 1] * dz
            if q1 < y_lo or q1 > y_hi:
                continue
            for g in range(groups):
                seen[g] = False
            for b in range(lo.shape[1]):
                inside = lo[c, b, 0] <= q0 <= hi[c, b, 0] and lo[c, b, 1] <= q1 <= hi[c, b, 1]
                if inside and lo[c, b, 2] <= q2 <= hi[c, b, 2]:
                    seen[group[b]] = True
            for g in range(groups):
                if seen[g]:
                    counts[c, g] += 1
    return counts


def _frames(T_request_tcp: Array) -> tuple[Array, Array]:
    """The candidates' rotations and translations as the kernels take them, shapes (K, 3, 3), (K, 3)."""
    return np.ascontiguousarray(T_request_tcp[:, :3, :3]), np.ascontiguousarray(T_request_tcp[:, :3, 3])


def close_fingers(
    points: Columns,
    sparse: Columns,
    scene: Columns,
    T_request_tcp: Array,
    gripper: Gripper,
    opts: PlanOptions,
    starts: Array,
    band: float,
) -> ClosedFingers:
    """Close the fingers of every candidate from its opening in ``starts`` (module docstring of rescore, 1 and 3).

    Args:
        points: The object's kept cloud, request frame, as its x, y and z columns, metres.
        sparse: At most :data:`~service.planner.faces.HAND_CHECK_POINTS` of them (the hand's checks).
        scene: The scene's other objects, as columns.
        T_request_tcp: The candidates, shape (K, 4, 4).
        gripper: The hand.
        opts: ``fit_margin`` and ``collision_margin``.
        starts: The openings the fingers close from, shape (K,), metres.
        band: The contacts' layer depth, metres (:func:`~service.planner.contacts.layer_band`).

    Returns:
        The contacts in the TCP frames (their normals are :func:`with_normals`' to find).
    """
    g = gripper
    count = T_request_tcp.shape[0]
    rots, shifts = _frames(T_request_tcp)
    between, contacts, anchors = _close_sides(
        points[0],
        points[1],
        points[2],
        rots,
        shifts,
        0.5 * g.finger_width,
        -g.finger_depth,
        g.finger_tip,
        0.5 * starts,
        band,
    )
    touching = between >= MIN_POINTS
    width = contacts[:, 1, 1] - contacts[:, 0, 1]
    reach = anchors.max(axis=1)  # the open fingers must pass outside the outermost points, not the layers' medians
    openings = np.where(touching, np.minimum(starts, 2.0 * (reach + g.clearance)), starts)
    # where the open fingers come down (matter under both is one wide object), and the hand opened
    open_lo, open_hi = hand_bounds(g, starts)
    hand_lo, hand_hi = hand_bounds(g, openings)
    margin = opts.collision_margin
    lo = np.concatenate([open_lo[:, 1:], hand_lo - margin], axis=1)
    hi = np.concatenate([open_hi[:, 1:], hand_hi + margin], axis=1)
    groups = np.array([0, 1, 2, 2, 2], dtype=np.int64)
    hits = _group_hits(sparse[0], sparse[1], sparse[2], rots, shifts, lo, hi, groups, 3)
    scene_hits = np.zeros(count, dtype=np.int64)
    if scene[0].shape[0]:
        scene_hits = _group_hits(
            scene[0], scene[1], scene[2], rots, shifts, hand_lo - margin, hand_hi + margin, np.zeros(3, np.int64), 1
        )[:, 0]
    reasons: list[str | None] = []
    details: list[str | None] = []
    for k in range(count):
        if not touching[k]:
            reasons.append("no_contact")
            details.append(f"the fingers close on {int(between[k])} points of the cloud")
        elif width[k] + opts.fit_margin > g.max_opening or min(hits[k, 0], hits[k, 1]) >= COLLISION_POINTS:
            reasons.append("too_wide")
            details.append(
                f"the fingers meet {width[k]:.3f} m apart with matter under both fingers open {starts[k]:.3f} m: the "
                f"object is wider here than that ({g.name} opens {g.max_opening:.3f} m, less a "
                f"{opts.fit_margin:.3f} m margin)"
            )
        elif hits[k, 2] >= COLLISION_POINTS or scene_hits[k] >= COLLISION_POINTS:
            object_hit = hits[k, 2] >= COLLISION_POINTS
            n, name = (hits[k, 2], "the object") if object_hit else (scene_hits[k], "another object")
            reasons.append("collides")
            details.append(f"{int(n)} points of {name} lie inside the hand open {openings[k]:.3f} m")
        else:
            reasons.append(None)
            details.append(None)
    # a candidate that does not close on the object stays open as it came; only a graspable one
    # keeps its anchors (where a pad on an edge presses, with_normals)
    stays_open = np.array([r in ("no_contact", "too_wide") for r in reasons], dtype=bool)
    openings = np.where(stays_open, starts, openings)
    anchors[np.array([r is not None for r in reasons], dtype=bool)] = np.nan
    return ClosedFingers(tuple(reasons), tuple(details), openings, contacts, np.full_like(contacts, np.nan), anchors)


def with_normals(c: ClosedFingers, T_request_tcp: Array, tree: cKDTree, points: Array, band: float) -> ClosedFingers:
    """``c`` in the request frame with its contacts' normals (module docstring, 2).

    A side whose fitted surface faces more than :data:`EDGE_ANGLE_DEG` away from its pad is an
    edge or a rim the pad presses on (the top's rim of a can whose far side the camera never
    saw): the contact takes the pad's normal, at the side's :data:`MIN_POINTS`-th outermost point
    (a rim has no layer to take the median of: inside its edge is the face seen edge-on), as a
    flat pad on an edge does. Candidates without contacts keep NaN.
    """
    rots, shifts = T_request_tcp[:, :3, :3], T_request_tcp[:, :3, 3]
    local = c.contacts.copy()
    normals = np.full_like(local, np.nan)
    rows = np.flatnonzero(~np.isnan(local).any(axis=(1, 2)))
    signs = np.array([-1.0, 1.0])
    pads = -signs[None, :, None] * rots[rows][:, None, :, 1]  # (n, 2, 3) inward: the -y pad pushes along +y
    at = np.einsum("nij,nsj->nsi", rots[rows], local[rows]) + shifts[rows][:, None, :]
    fitted = surface_normals(tree, points, at.reshape(-1, 3), pads.reshape(-1, 3), band).reshape(-1, 2, 3)
    edge = np.einsum("nsi,nsi->ns", fitted, pads) < np.cos(np.radians(EDGE_ANGLE_DEG))
    fitted[edge] = pads[edge]
    moved = edge & np.isfinite(c.anchors[rows])
    at_anchor = local[rows]
    at_anchor[:, :, 1] = np.where(moved, signs[None, :] * c.anchors[rows], at_anchor[:, :, 1])
    local[rows] = at_anchor
    normals[rows] = fitted
    request = np.einsum("kij,ksj->ksi", rots, local) + shifts[:, None, :]
    return ClosedFingers(c.reasons, c.details, c.openings, request, normals, c.anchors)


def below_support(
    T_request_tcp: Array, gripper: Gripper, openings: Array, obj: ObjectCloud, clearance: float
) -> NDArray[np.bool_]:
    """Whether a corner of each candidate's hand lies lower than ``clearance`` above the object's box's bottom, (K,)."""
    lo, hi = hand_bounds(gripper, openings)  # (K, 3 boxes, 3)
    bits = (np.arange(8)[:, None] >> np.arange(3)[None, :]) & 1  # corner c takes hi on axis j where bit j is set
    corners = np.where(bits[None, None].astype(bool), hi[:, :, None, :], lo[:, :, None, :])  # (K, 3, 8, 3)
    up = obj.up
    heights = np.einsum("kbcj,kj->kbc", corners, np.einsum("kij,i->kj", T_request_tcp[:, :3, :3], up))
    heights += (T_request_tcp[:, :3, 3] @ up)[:, None, None]
    box = obj.box
    bottom = float(box.center @ obj.up - 0.5 * np.abs(box.rotation.T @ obj.up) @ box.extents)
    return np.asarray(heights.min(axis=(1, 2), initial=np.inf) < bottom + clearance)
