"""The minimum-area rectangle enclosing planar points: the footprint of a gravity-aligned box.

Rotating calipers over the 2-D convex hull (scipy's Qhull), after the Akl-Toussaint prefilter
drops the points that cannot be hull vertices.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from screwmetric.compiled import columns, compiled
from screwmetric.errors import DegenerateCloudError

Vector = NDArray[np.float64]


class Rectangle2D(NamedTuple):
    """A rectangle in the plane.

    Attributes:
        center: Shape (2,).
        axes: Shape (2, 2); row k is unit side direction k; rows are right-handed.
        extents: Side lengths along the two axes, shape (2,); ``extents[0] >= extents[1]``.
    """

    center: Vector
    axes: NDArray[np.float64]
    extents: Vector


#: Directions of the Akl-Toussaint prefilter (8, every 45 degrees), shape (8, 2).
_OCTAGON = np.stack([np.cos(np.arange(8) * np.pi / 4), np.sin(np.arange(8) * np.pi / 4)], axis=1)


def _hull_candidates(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Drop the points strictly inside the octagon of extreme points (Akl-Toussaint).

    They cannot be hull vertices, so the hull stays exact and Qhull sees a few hundred points
    instead of 10^5.
    """
    if points.shape[0] < 64:
        return points
    proj = _OCTAGON @ points.T  # (8, N): rows contiguous, so the reductions below are fast
    poly = points[np.argmax(proj, axis=1)]  # extreme point per direction, counter-clockwise
    edges = np.roll(poly, -1, axis=0) - poly
    keep = edges[:, 0] ** 2 + edges[:, 1] ** 2 > 0
    poly, edges = poly[keep], edges[keep]
    if poly.shape[0] < 3:
        return points
    # Inside = strictly left of every (counter-clockwise) edge: n_e . p > n_e . v_e, n_e = (-e_y, e_x).
    normals = np.stack([-edges[:, 1], edges[:, 0]], axis=1)
    offsets = np.sum(normals * poly, axis=1) + 1e-12
    inside = np.all(normals @ points.T > offsets[:, None], axis=0)
    kept: NDArray[np.float64] = points[~inside]
    return kept


def min_area_rectangle(points_2d: ArrayLike) -> Rectangle2D:
    """Minimum-area enclosing rectangle of planar points (rotating calipers on the hull).

    The optimal rectangle has a side collinear with a hull edge, so every hull edge direction is
    tried at once: hull vertices are projected on each edge direction and its normal and the
    smallest product of spans wins. The first axis is the longer side, signed so that its first
    non-zero coordinate is positive.

    Args:
        points_2d: Shape (N, 2), N >= 3, not collinear.

    Returns:
        The rectangle.

    Raises:
        DegenerateCloudError: the points are collinear or coincident (no 2-D hull).
    """
    from scipy.spatial import ConvexHull, QhullError

    pts = _hull_candidates(np.asarray(points_2d, dtype=np.float64))
    try:
        hull = pts[ConvexHull(pts).vertices]
    except (QhullError, ValueError) as exc:
        raise DegenerateCloudError(
            "the cloud's footprint on the plane normal to up is a line or a point; "
            "check `up` or send a view that shows the object's width",
            field="points",
        ) from exc
    edges = np.roll(hull, -1, axis=0) - hull
    lengths = np.linalg.norm(edges, axis=1)
    dirs = edges[lengths > 0] / lengths[lengths > 0, None]
    normals = np.stack([-dirs[:, 1], dirs[:, 0]], axis=1)
    along = hull @ dirs.T  # (h, e)
    across = hull @ normals.T
    span_a = along.max(axis=0) - along.min(axis=0)
    span_b = across.max(axis=0) - across.min(axis=0)
    best = int(np.argmin(span_a * span_b))
    d, n = dirs[best], normals[best]
    mid_a = 0.5 * (along[:, best].max() + along[:, best].min())
    mid_b = 0.5 * (across[:, best].max() + across[:, best].min())
    center = mid_a * d + mid_b * n
    ext = np.array([span_a[best], span_b[best]])
    if ext[1] > ext[0]:
        d, n, ext = n, -d, ext[::-1].copy()
    lead = d[np.flatnonzero(np.abs(d) > 1e-12)[0]]
    if lead < 0:
        d, n = -d, -n
    return Rectangle2D(center, np.stack([d, n]), ext)


#: Fraction of the points each side of the footprint may leave out when its yaw is chosen.
YAW_TRIM = 0.02
#: Points (a fixed stride through the cloud) the yaw search projects.
YAW_SAMPLE = 500


@compiled
def _trimmed_spans(
    x: NDArray[np.float64], y: NDArray[np.float64], cos: NDArray[np.float64], sin: NDArray[np.float64], lo: int, hi: int
) -> NDArray[np.float64]:  # pragma: no cover - compiled
    """Per angle and side, the ``hi``-th minus the ``lo``-th smallest projection (from 0), shape (2, A).

    Side 0 projects on ``(cos, sin)``, side 1 on ``(-sin, cos)``. The ``lo + 1`` smallest and the
    ``n - hi`` largest values are kept in two short sorted buffers as the points pass: the same
    order statistics as a sort, without sorting ``n`` values per angle.
    """
    n = x.shape[0]
    small = np.empty(lo + 1)
    large = np.empty(n - hi)  # descending
    out = np.empty((2, cos.shape[0]))
    for a in range(cos.shape[0]):
        for side in range(2):
            filled_s = 0
            filled_l = 0
            for k in range(n):
                v = x[k] * cos[a] + y[k] * sin[a] if side == 0 else y[k] * cos[a] - x[k] * sin[a]
                if filled_s < lo + 1 or v < small[filled_s - 1]:  # into the smallest, in order
                    i = min(filled_s, lo)
                    while i > 0 and small[i - 1] > v:
                        small[i] = small[i - 1]
                        i -= 1
                    small[i] = v
                    filled_s = min(filled_s + 1, lo + 1)
                if filled_l < n - hi or v > large[filled_l - 1]:  # into the largest, in order
                    i = min(filled_l, n - hi - 1)
                    while i > 0 and large[i - 1] < v:
                        large[i] = large[i - 1]
                        i -= 1
                    large[i] = v
                    filled_l = min(filled_l + 1, n - hi)
            out[side, a] = large[n - hi - 1] - small[lo]
    return out


def _trimmed_areas(points_2d: NDArray[np.float64], angles: NDArray[np.float64]) -> NDArray[np.float64]:
    """Area of the trimmed footprint (the ``YAW_TRIM``..``1 - YAW_TRIM`` range on both sides) per angle.

    Each side's range runs from the ``lo``-th to the ``hi``-th smallest projection (from 0),
    ``lo = floor(YAW_TRIM (n - 1))`` and ``hi = ceil((1 - YAW_TRIM) (n - 1))``: a compiled pass
    (:func:`_trimmed_spans`), tested against the sorted projections.
    """
    n = points_2d.shape[0]
    lo, hi = int(YAW_TRIM * (n - 1)), int(np.ceil((1.0 - YAW_TRIM) * (n - 1)))
    x, y = columns(points_2d)
    spans = _trimmed_spans(x, y, np.cos(angles), np.sin(angles), lo, hi)
    return np.asarray(spans[0] * spans[1], dtype=np.float64)


def robust_footprint_axes(points_2d: ArrayLike) -> NDArray[np.float64]:
    """Side directions of a footprint that strays cannot turn: the yaw of least trimmed area.

    The minimum-area rectangle of the hull follows the outermost points, so a few flying pixels
    at a corner can turn it by degrees (8 were seen on a simulated D415 capture of a cracker box).
    Here the yaw minimises the area of the footprint with :data:`YAW_TRIM` of the points left out
    on each side: every 3 degrees over 0..90 on at most :data:`YAW_SAMPLE` points, then every 0.25
    degree within 3 degrees of the best.

    Args:
        points_2d: Shape (N, 2), N >= 3.

    Returns:
        Shape (2, 2): rows are the unit side directions (right-handed), in no particular order.
    """
    pts = np.asarray(points_2d, dtype=np.float64)
    sample = pts[:: max(1, pts.shape[0] // YAW_SAMPLE)]
    sample = sample - np.median(sample, axis=0)
    coarse = np.radians(np.arange(0.0, 90.0, 3.0))
    best = float(coarse[int(np.argmin(_trimmed_areas(sample, coarse)))])
    fine = best + np.radians(np.arange(-3.0, 3.0001, 0.25))
    yaw = float(fine[int(np.argmin(_trimmed_areas(sample, fine)))])
    d = np.array([np.cos(yaw), np.sin(yaw)])
    return np.stack([d, np.array([-d[1], d[0]])])
