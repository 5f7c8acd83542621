"""A task-agnostic antipodal grasp sampler on the captured cloud: the generic generator of the re-rank arms.

It stands in for a third-party parallel-jaw grasp generator (GPD, Dex-Net's antipodal sampler):
it sees the cloud, the hand and the table, never the task, its screw or its load, so its ranking
is the same whatever is to be done with the object. It may clean the cloud for itself (a
generator does); the service still gets the cloud as the camera made it. Base frame throughout
(z up, metres); poses in our TCP convention (``docs/conventions.md``: ``z`` = approach into the
object, ``y`` = closing axis, ``x = y x z``, origin midway between the fingers).

1. **Cloud.** Points less than :data:`TABLE_MARGIN` above the table top are dropped (table
   bleed), then statistical outliers (open3d ``remove_statistical_outlier``) and every DBSCAN
   cluster but the largest (flying pixels that survive in groups).
2. **Normals.** open3d ``estimate_normals`` (a plane fitted to at most :data:`NORMAL_NN` neighbours
   within :data:`NORMAL_RADIUS`), turned outward: away from the cleaned cloud's centroid (right on
   convex objects; the inner walls of a concave one, a mug's, come out turned the wrong way).
3. **Antipodal pairs.** ``seeds`` points drawn with the seeded generator; for a seed ``p`` with
   outward normal ``n``, the opposite contact is the farthest point ``q`` within
   :data:`LINE_RADIUS` of the line ``p - t n``, :data:`MIN_WIDTH` <= t <= :data:`MAX_WIDTH`, whose
   outward normal is within the friction cone about ``-n`` (half-angle ``atan(mu)``, ``mu`` =
   :data:`FRICTION`). The closing axis is the bisector ``(n_q - n_p) / |n_q - n_p|``, kept only
   when both contacts' normals lie within the cone about it.
4. **Hand placements.** Approach directions perpendicular to the closing axis every
   ``360 / approach_steps`` degrees, none pointing upwards (never from below the table); for each,
   the TCP at the pair's midpoint and pushed :data:`DEPTHS` further along the approach. The
   points between the open fingers (the slab ``|x| <= finger_width / 2``, ``-finger_depth <= z
   <= finger_tip``, ``|y| <= MAX_OPENING / 2`` in the TCP frame) centre the TCP on their extent
   along ``y``, which must be at most :data:`MAX_WIDTH` and at most :data:`WIDTH_TOLERANCE` more
   than the pair's distance (or the pads would meet something else first); the opening is that
   extent plus ``OPENING_CLEARANCE``. A placement is dropped when the palm or a finger
   (:class:`HandModel`, the fingers at that opening), swept back along the approach to the
   pre-grasp, holds :data:`COLLISION_POINTS` points or more, or reaches lower than
   :data:`HAND_TABLE_CLEARANCE` above the table. The deepest placement that passes is kept; the
   grasp's width is the pair's distance along the closing axis.
5. **Quality**, task-agnostic: :data:`ANTIPODAL_WEIGHT` x ``(1 - worst contact angle / cone)`` +
   :data:`OVERLAP_WEIGHT` x the share of the fingers' length the object fills (deep grasps hold
   better). Best first; a grasp within :data:`NMS_DISTANCE` and :data:`NMS_ANGLE` of a better one
   is dropped; each kept grasp is followed by its twin turned 180 degrees about the approach
   (the same grasp, the other wrist), which the arm may reach where it cannot reach the first.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import open3d as o3d
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from sim_harness.panda import MAX_OPENING, OPENING_CLEARANCE, T_TCP_TWIN, TCP_OFFSET
from sim_harness.scene import TABLE_TOP_Z

Array = NDArray[np.float64]

#: Coulomb friction coefficient the sampler assumes at the pads: the metric's default and below
#: every catalogue object's own (0.35 to 0.9), so a pair inside its cone holds on any of them.
FRICTION = 0.3
#: Widest extent between the fingers, metres: the open fingers (0.08 m) leave 2.5 mm a side
#: (the catalogue's widest objects are 0.07 m across, and the camera's noise widens them).
MAX_WIDTH = MAX_OPENING - 0.005
#: How much wider than the pair the object between the fingers may be, metres: wider, and the
#: pads meet another part of it (an edge, a bulge) before the pair's contacts.
WIDTH_TOLERANCE = 0.008
#: Narrowest pair, metres (closer points are one surface's noise, not two sides).
MIN_WIDTH = 0.005
#: Points lower than this above the table top are the table, metres.
TABLE_MARGIN = 0.004
#: Lowest the hand may reach above the table top, metres.
HAND_TABLE_CLEARANCE = 0.003
#: Normal estimation: neighbourhood radius (metres) and most neighbours.
NORMAL_RADIUS = 0.008
NORMAL_NN = 30
#: Statistical outlier removal: neighbours and the distance cut in standard deviations.
OUTLIER_NN = 20
OUTLIER_STD = 2.0
#: DBSCAN clustering: neighbourhood radius (metres) and least points of a core point.
CLUSTER_EPS = 0.01
CLUSTER_MIN_POINTS = 8
#: How far off the closing line the opposite contact may lie, metres (about the voxel pitch).
LINE_RADIUS = 0.004
#: How far the TCP is pushed past the pair's midpoint along the approach, metres (deepest kept).
DEPTHS = (0.0, 0.01, 0.02, 0.03)
#: Least points between the fingers of a grasp.
MIN_CLOSING_POINTS = 5
#: A hand box holding this many cloud points collides (fewer are noise).
COLLISION_POINTS = 3
#: Growth of the hand boxes in the collision check, metres.
COLLISION_MARGIN = 0.002
#: Voxel edge of the cloud the hand placements are checked against, metres (averaged points).
COLLISION_VOXEL = 0.004
#: Placements checked in one batch (memory: CHUNK x N x 3 floats).
CHUNK = 128
#: Pre-grasp distance, backed off along the approach, metres.
PREGRASP_DISTANCE = 0.1
#: Weights of the quality: antipodality and the fingers' overlap with the object.
ANTIPODAL_WEIGHT = 0.5
OVERLAP_WEIGHT = 0.5
#: Non-maximum suppression: TCPs closer than this (metres) with approach and closing axes within
#: NMS_ANGLE are one grasp.
NMS_DISTANCE = 0.01
NMS_ANGLE = math.radians(20.0)
#: Largest upward component of an approach (0: horizontal at most, never from below).
MAX_APPROACH_RISE = 1e-9


#: Flange to the palm's face, metres: the housing's lowest face, 0.066 m out (docs/harness.md), plus
#: 1.4 mm of the contact margin Bullet keeps about the simulated hull.
PALM_FACE = 0.0674


@dataclass(frozen=True)
class HandModel:
    """The Panda hand as three boxes in the TCP frame (metres), the harness's own copy.

    Franka's hand datasheet and ``franka_description``: the palm's face sits :data:`PALM_FACE` out
    of the flange, the TCP :data:`~sim_harness.panda.TCP_OFFSET` out, so the fingers reach
    ``finger_depth`` in front of the palm (the simulated hull's face: ``tests/sim_harness/
    test_gripper.py`` probes it) and their tips ``finger_tip`` past the TCP.

    Attributes:
        palm_height: Palm size along the approach (flange to the palm's face).
        finger_depth: Palm face to TCP along the approach.
        finger_tip: Fingertips past the TCP.
        finger_width: Finger size along x.
        finger_thickness: Finger size along y.
        palm_length: Palm size along y (the closing axis).
        palm_width: Palm size along x.
    """

    palm_height: float = PALM_FACE
    finger_depth: float = TCP_OFFSET - PALM_FACE
    finger_tip: float = 0.009
    finger_width: float = 0.022
    finger_thickness: float = 0.013
    palm_length: float = 0.21
    palm_width: float = 0.065

    def boxes(self, half: Array, sweep: float = 0.0) -> tuple[Array, Array]:
        """The palm and the two fingers, their inner faces ``half`` (C,) off the TCP, each swept ``sweep`` back.

        Returns:
            ``lo``, ``hi``: the corners in the TCP frame, shape (C, 3, 3) (placement, box, axis),
            metres; box 0 the palm, 1 the ``+y`` finger, 2 the ``-y`` finger.
        """
        lo, hi = np.empty((len(half), 3, 3)), np.empty((len(half), 3, 3))
        fw, pw, fd = self.finger_width / 2, self.palm_width / 2, self.finger_depth
        lo[:, :, 0], hi[:, :, 0] = [-pw, -fw, -fw], [pw, fw, fw]
        lo[:, 0, 1], hi[:, 0, 1] = -self.palm_length / 2, self.palm_length / 2
        lo[:, 1, 1], hi[:, 1, 1] = half, half + self.finger_thickness
        lo[:, 2, 1], hi[:, 2, 1] = -half - self.finger_thickness, -half
        lo[:, :, 2] = [-fd - self.palm_height - sweep, -fd - sweep, -fd - sweep]
        hi[:, :, 2] = [-fd, self.finger_tip, self.finger_tip]
        return lo, hi


@dataclass(frozen=True)
class AntipodalGrasps:
    """Sampled grasps, best first (K of them), base frame.

    Attributes:
        T_base_tcp: TCP poses, shape (K, 4, 4).
        T_base_pregrasp: The same backed off :data:`PREGRASP_DISTANCE` along ``-approach``, (K, 4, 4).
        widths: The distance between the pair's contacts along the closing axis, (K,), metres.
        openings: The pre-grasp openings: the extent of every point between the fingers along the
            closing axis (at least the width) plus ``OPENING_CLEARANCE``, at most the hand's, (K,).
        contacts: The pair's two points, (K, 2, 3), metres.
        angles: The worst angle between the closing axis and a contact's normal, (K,), radians.
        quality: The sampler's own score (module docstring), (K,).
        points: Points of the cloud left after cleaning.
        sample_ms: Time the sampling took, milliseconds.
    """

    T_base_tcp: Array
    T_base_pregrasp: Array
    widths: Array
    openings: Array
    contacts: Array
    angles: Array
    quality: Array
    points: int
    sample_ms: float

    def __len__(self) -> int:
        """Number of grasps."""
        return int(self.widths.shape[0])


def clean_cloud(points: Array, table_z: float = TABLE_TOP_Z) -> Array:
    """The object's points as the sampler keeps them (step 1 of the module docstring), shape (M, 3)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1) & (pts[:, 2] > table_z + TABLE_MARGIN)]
    if len(pts) <= OUTLIER_NN:
        return pts
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    cloud, _ = cloud.remove_statistical_outlier(nb_neighbors=OUTLIER_NN, std_ratio=OUTLIER_STD)
    labels = np.asarray(cloud.cluster_dbscan(eps=CLUSTER_EPS, min_points=CLUSTER_MIN_POINTS))
    kept = np.asarray(cloud.points)
    if labels.size and labels.max() >= 0:
        kept = kept[labels == np.bincount(labels[labels >= 0]).argmax()]
    return np.asarray(kept, dtype=np.float64)


def outward_normals(points: Array) -> Array:
    """Unit normals of ``points`` (M, 3), turned away from their centroid, shape (M, 3)."""
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=NORMAL_RADIUS, max_nn=NORMAL_NN))
    normals = np.asarray(cloud.normals, dtype=np.float64)
    flip = np.einsum("ij,ij->i", normals, points - points.mean(axis=0)) < 0.0
    normals[flip] *= -1.0
    return normals


def _pairs(points: Array, normals: Array, seeds: NDArray[np.int64], cos_cone: float) -> tuple[Array, Array, Array]:
    """Antipodal pairs from ``seeds`` (step 3): contacts (P, 2, 3), closing axes (P, 3), worst angles (P,)."""
    tree = cKDTree(points)
    steps = np.arange(MIN_WIDTH, MAX_WIDTH + LINE_RADIUS, LINE_RADIUS)
    inward = -normals[seeds]
    probes = points[seeds, None] + steps[None, :, None] * inward[:, None]  # (S, T, 3) along each line
    near = tree.query_ball_point(probes, math.sqrt(1.25) * LINE_RADIUS)  # covers the line's LINE_RADIUS tube
    contacts, axes, angles = [], [], []
    for s, i in enumerate(seeds):
        j = np.unique(np.concatenate([np.asarray(hit, dtype=np.int64) for hit in near[s]]))
        rel = points[j] - points[i]
        t = rel @ inward[s]
        off = np.linalg.norm(rel - t[:, None] * inward[s], axis=1)
        ok = (t >= MIN_WIDTH) & (t <= MAX_WIDTH) & (off <= LINE_RADIUS) & (normals[j] @ inward[s] >= cos_cone)
        if not ok.any():
            continue
        k = int(j[ok][np.argmax(t[ok])])
        axis = normals[k] - normals[i]
        axis /= np.linalg.norm(axis)
        worst = min(float(-normals[i] @ axis), float(normals[k] @ axis))
        if worst < cos_cone:
            continue
        contacts.append(np.stack([points[i], points[k]]))
        axes.append(axis)
        angles.append(math.acos(min(1.0, worst)))
    if not axes:
        return np.zeros((0, 2, 3)), np.zeros((0, 3)), np.zeros(0)
    return np.asarray(contacts), np.asarray(axes), np.asarray(angles)


def _approach_frames(axes: Array, steps: int) -> Array:
    """TCP rotations (P, A, 3, 3) for each closing axis (P, 3): approaches every 360/steps degrees, downward first."""
    down = np.array([0.0, 0.0, -1.0])
    e1 = down - (axes @ down)[:, None] * axes
    flat = np.linalg.norm(e1, axis=1) < 1e-6  # a vertical closing axis: start from a horizontal approach
    e1[flat] = np.cross(axes[flat], np.array([1.0, 0.0, 0.0]))
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(axes, e1)
    phi = 2.0 * np.pi * np.arange(steps) / steps
    z = np.cos(phi)[None, :, None] * e1[:, None] + np.sin(phi)[None, :, None] * e2[:, None]
    y = np.broadcast_to(axes[:, None], z.shape)
    return np.stack([np.cross(y, z), y, z], axis=-1)


@dataclass(frozen=True)
class AntipodalSampler:
    """The sampler's settings (the module docstring says what each step does).

    Attributes:
        seeds: Points drawn as first contacts.
        approach_steps: Approach directions tried around each closing axis.
        max_grasps: Most grasps returned (twins included).
        friction: The friction coefficient of the cone, ``atan(friction)`` its half-angle.
        hand: The hand's boxes.
        table_z: Height of the table top, metres.
    """

    seeds: int = 300
    approach_steps: int = 12
    max_grasps: int = 100
    friction: float = FRICTION
    hand: HandModel = HandModel()
    table_z: float = TABLE_TOP_Z

    def sample(self, points: Array, rng: np.random.Generator | int = 0) -> AntipodalGrasps:
        """Antipodal grasps of a cloud ``points`` (N, 3), base frame, best first; ``rng`` (or its seed) draws."""
        start = time.perf_counter()
        gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        pts = clean_cloud(points, self.table_z)
        if len(pts) < NORMAL_NN:
            return _empty(len(pts), start)
        normals = outward_normals(pts)
        seeds = gen.choice(len(pts), size=min(self.seeds, len(pts)), replace=False)
        contacts, axes, angles = _pairs(pts, normals, seeds, math.cos(math.atan(self.friction)))
        if not len(axes):
            return _empty(len(pts), start)
        frames = _approach_frames(axes, self.approach_steps)  # (P, A, 3, 3)
        pair, approach = np.nonzero(frames[..., 2, 2] <= MAX_APPROACH_RISE)
        R = frames[pair, approach]
        centre = contacts[pair].mean(axis=1)
        span = np.einsum("ij,ij->i", contacts[pair, 1] - contacts[pair, 0], R[:, :, 1])
        best, width, shift, overlap = self._placements(_decimated(pts), centre, R, span)
        keep = np.flatnonzero(best >= 0)
        if not keep.size:
            return _empty(len(pts), start)
        cone = math.atan(self.friction)
        width, shift, overlap = width[keep], shift[keep], overlap[keep]
        R = R[keep]
        origin = centre[keep] + np.asarray(DEPTHS)[best[keep], None] * R[:, :, 2] + shift[:, None] * R[:, :, 1]
        quality = ANTIPODAL_WEIGHT * (1.0 - angles[pair[keep]] / cone) + OVERLAP_WEIGHT * overlap
        order = _suppress(origin, R, quality, max(1, self.max_grasps // 2))
        rot = np.stack([R[order], R[order] @ T_TCP_TWIN[:3, :3]], axis=1).reshape(-1, 3, 3)[: self.max_grasps]
        idx = np.repeat(order, 2)[: self.max_grasps]
        T = np.tile(np.eye(4), (len(idx), 1, 1))
        T[:, :3, :3], T[:, :3, 3] = rot, origin[idx]
        pre = T.copy()
        pre[:, :3, 3] -= PREGRASP_DISTANCE * rot[:, :, 2]
        return AntipodalGrasps(
            T_base_tcp=T,
            T_base_pregrasp=pre,
            widths=span[keep][idx],
            openings=np.minimum(np.maximum(width, span[keep])[idx] + OPENING_CLEARANCE, MAX_OPENING),
            contacts=contacts[pair[keep]][idx],
            angles=angles[pair[keep]][idx],
            quality=quality[idx],
            points=len(pts),
            sample_ms=(time.perf_counter() - start) * 1e3,
        )

    def _placements(
        self, points: Array, centre: Array, R: Array, span: Array
    ) -> tuple[NDArray[np.int64], Array, Array, Array]:
        """Step 4 for TCPs at ``centre`` (C, 3) with rotations ``R`` (C, 3, 3), pushed each of :data:`DEPTHS`.

        ``span`` (C,) is each pair's distance along its closing axis, metres: the object between the
        fingers may be at most :data:`WIDTH_TOLERANCE` wider.

        Returns:
            Per placement the index into :data:`DEPTHS` of the deepest that passes (-1: none), and
            there the width (metres), the TCP's shift along ``y`` onto the width's middle (metres)
            and the share of the fingers' length the object fills, each shape (C,).
        """
        h = self.hand
        m = COLLISION_MARGIN
        best = np.full(len(centre), -1, dtype=np.int64)
        width, shift, overlap = (np.zeros(len(centre)) for _ in range(3))
        for lo in range(0, len(centre), CHUNK):
            sl = slice(lo, lo + CHUNK)
            local = (points[None] - centre[sl, None]) @ R[sl]  # (c, N, 3) in the TCP frame at depth 0
            x, y, z0 = local[..., 0], local[..., 1], local[..., 2]
            in_x = np.abs(x) <= h.finger_width / 2
            palm_x, finger_x = np.abs(x) <= h.palm_width / 2 + m, np.abs(x) <= h.finger_width / 2 + m
            for d, depth in enumerate(DEPTHS):
                z = z0 - depth
                between = in_x & (z >= -h.finger_depth) & (z <= h.finger_tip) & (np.abs(y) <= MAX_OPENING / 2)
                count = between.sum(axis=1)
                y_hi = np.where(between, y, -np.inf).max(axis=1)
                y_lo = np.where(between, y, np.inf).min(axis=1)
                z_lo = np.where(between, z, np.inf).min(axis=1)
                w = np.where(count > 0, y_hi - y_lo, np.inf)
                s = np.where(count > 0, 0.5 * (y_hi + y_lo), 0.0)
                half = 0.5 * np.minimum(w + OPENING_CLEARANCE, MAX_OPENING)
                box_lo, box_hi = h.boxes(half, sweep=PREGRASP_DISTANCE)
                yc = y - s[:, None]  # about the centred TCP
                hits = np.zeros(x.shape, dtype=bool)
                for b, in_box_x in enumerate((palm_x, finger_x, finger_x)):
                    lo_b, hi_b = box_lo[:, b, :, None] - m, box_hi[:, b, :, None] + m  # (c, 3, 1)
                    hits |= in_box_x & (yc >= lo_b[:, 1]) & (yc <= hi_b[:, 1]) & (z >= lo_b[:, 2]) & (z <= hi_b[:, 2])
                origin = centre[sl] + depth * R[sl, :, 2] + s[:, None] * R[sl, :, 1]
                rz = R[sl, 2, None, :]  # the base z of each TCP axis, (c, 1, 3)
                lowest = origin[:, 2] + np.minimum(rz * box_lo, rz * box_hi).sum(axis=2).min(axis=1)
                ok = (count >= MIN_CLOSING_POINTS) & (w <= np.minimum(MAX_WIDTH, span[sl] + WIDTH_TOLERANCE))
                ok &= (hits.sum(axis=1) < COLLISION_POINTS) & (lowest >= self.table_z + HAND_TABLE_CLEARANCE)
                at = np.flatnonzero(ok) + lo
                best[at], width[at], shift[at] = d, w[ok], s[ok]
                overlap[at] = (h.finger_tip - np.maximum(z_lo[ok], -h.finger_depth)) / (h.finger_depth + h.finger_tip)
        return best, width, shift, overlap


def _decimated(points: Array) -> Array:
    """``points`` (M, 3) averaged on a :data:`COLLISION_VOXEL` grid (open3d), shape (L, 3)."""
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points)).voxel_down_sample(COLLISION_VOXEL)
    return np.asarray(cloud.points, dtype=np.float64)


def _suppress(origin: Array, R: Array, quality: Array, limit: int) -> NDArray[np.int64]:
    """Indices best first, dropping grasps within NMS_DISTANCE and NMS_ANGLE of a better one; at most ``limit``."""
    cos = math.cos(NMS_ANGLE)
    kept: list[int] = []
    for i in np.argsort(-quality, kind="stable"):
        if kept:
            k = np.asarray(kept)
            near = np.linalg.norm(origin[k] - origin[i], axis=1) < NMS_DISTANCE
            same = (R[k, :, 2] @ R[i, :, 2] > cos) & (np.abs(R[k, :, 1] @ R[i, :, 1]) > cos)
            if np.any(near & same):
                continue
        kept.append(int(i))
        if len(kept) == limit:
            break
    return np.asarray(kept, dtype=np.int64)


def _empty(points: int, start: float) -> AntipodalGrasps:
    z = np.zeros
    ms = (time.perf_counter() - start) * 1e3
    return AntipodalGrasps(z((0, 4, 4)), z((0, 4, 4)), z(0), z(0), z((0, 2, 3)), z(0), z(0), points, ms)
