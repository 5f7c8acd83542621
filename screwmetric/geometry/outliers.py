"""Statistical outliers of a cloud: a voxel-density test and the detached pieces.

Used by :mod:`screwmetric.geometry.conditioning` for ``cloud_filter="robust"`` (docs/geometry.md):
a point is an outlier when its 3 x 3 x 3 voxel neighbourhood is far sparser than the cloud's
typical one, or when it lies far outside the cloud's bulk; then the small connected pieces of what
is left go (a tight clump of flying pixels that landed on the table behind the object).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from screwmetric.compiled import compiled
from screwmetric.geometry.vectors import cross
from screwmetric.geometry.voxels import neighbourhood_counts, piece_sizes

Array = NDArray[np.float64]

#: A point is an outlier when its neighbourhood holds fewer than this fraction of the median count.
DENSITY_FRACTION = 0.2
#: ... or fewer than this many points.
DENSITY_MIN_COUNT = 3
#: Points farther than this beyond the cloud's 0.5 %-99.5 % range on an axis are outliers, metres.
RANGE_MARGIN = 0.02
#: Voxel edges the density test tries, finest first, until the median neighbourhood holds
#: :data:`DENSITY_TARGET` points (a sparse cloud needs larger voxels to see its own surface).
DENSITY_VOXELS = (0.005, 0.01, 0.02)
#: Median neighbourhood count the density test wants.
DENSITY_TARGET = 20
#: The dense voxel grid of the density test has at most this many cells (coarser voxels beyond).
DENSITY_MAX_CELLS = 4_000_000
#: Points per axis at most in the quantiles that bound the density grid (a fixed stride).
_RANGE_SAMPLE = 4096


class Density(NamedTuple):
    """How dense a cloud is around each point (:func:`neighbourhood_density`).

    Attributes:
        counts: Points in each point's 3 x 3 x 3 voxel neighbourhood, shape (N,).
        outside: Points more than :data:`RANGE_MARGIN` outside the 0.5 %-99.5 % range, shape (N,).
        voxel: The voxel edge used, metres.
        typical: The median neighbourhood count.
        voxel_index: Each point's voxel, a flat index into ``grid_shape``, shape (N,).
        grid_shape: The voxel grid's shape (one voxel of padding each side).
    """

    counts: NDArray[np.int64]
    outside: NDArray[np.bool_]
    voxel: float
    typical: float
    voxel_index: NDArray[np.int64]
    grid_shape: tuple[int, int, int]

    @property
    def spacing(self) -> float:
        """Typical distance between neighbouring points on the surface, metres.

        A neighbourhood ``3 voxel`` on a side cuts about ``(3 voxel)^2`` of surface, so the areal
        density is ``typical / (3 voxel)^2`` and the spacing its inverse square root.
        """
        return float(3.0 * self.voxel / np.sqrt(max(self.typical, 1.0)))


def _median(values: NDArray[np.int64]) -> float:
    """``np.median`` of non-negative integers by counting (ten times faster than a sort here); 0 when empty.

    The ``r``-th smallest value (from 0) is the first whose cumulative count exceeds ``r``.
    """
    if values.size == 0:
        return 0.0
    cumulative = np.cumsum(np.bincount(values))
    n = values.shape[0]
    lower, upper = np.searchsorted(cumulative, [(n - 1) // 2, n // 2], side="right")
    return 0.5 * float(lower + upper)


def neighbourhood_density(points: Array) -> Density:
    """Neighbourhood counts on the finest of :data:`DENSITY_VOXELS` that sees the cloud's surface.

    The voxel is the finest whose median neighbourhood holds :data:`DENSITY_TARGET` points, so the
    counts mean the same on a dense 20,000-point capture and on a sparse 1,200-point one.

    Args:
        points: Shape (N, 3), metres, finite.
    """
    stride = max(1, points.shape[0] // _RANGE_SAMPLE)
    sample = np.ascontiguousarray(points[::stride].T)  # (3, n): one contiguous row per axis
    n = sample.shape[1]
    k_lo, k_hi = int(0.005 * (n - 1)), int(np.ceil(0.995 * (n - 1)))
    ordered = np.partition(sample, [k_lo, k_hi], axis=1)  # the two order statistics, no full sort
    lower = ordered[:, k_lo] - RANGE_MARGIN
    upper = ordered[:, k_hi] + RANGE_MARGIN
    span = upper - lower
    none = np.zeros(points.shape[0], dtype=np.int64)
    result = Density(none, np.zeros(points.shape[0], dtype=bool), 0.0, 0.0, none, (1, 1, 1))
    for voxel in DENSITY_VOXELS:
        voxel = max(voxel, float(np.prod(span) / DENSITY_MAX_CELLS) ** (1.0 / 3.0))
        counts, outside, index, shape = neighbourhood_counts(points, lower, span, voxel)
        inner = counts[::stride][~outside[::stride]]
        result = Density(counts, outside, voxel, _median(inner), index, shape)
        if result.typical >= DENSITY_TARGET:
            break
    return result


def density_outliers(density: Density) -> NDArray[np.bool_]:
    """Statistical outliers: points whose neighbourhood is far sparser than the cloud's.

    A point is an outlier when it lies more than :data:`RANGE_MARGIN` outside the cloud's
    0.5 %-99.5 % range on an axis, or when its neighbourhood holds fewer than
    ``max(DENSITY_MIN_COUNT, DENSITY_FRACTION * typical)`` points.

    Returns:
        Shape (N,), ``True`` for an outlier.
    """
    limit = max(DENSITY_MIN_COUNT, DENSITY_FRACTION * density.typical)
    return np.asarray(density.outside | (density.counts < limit))


#: Connected pieces of the filtered cloud holding fewer than this fraction of the largest one's
#: points are strays (a clump of flying pixels that landed on the table behind the object).
COMPONENT_FRACTION = 0.1


def detached_pieces(density: Density, keep: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Points of the small pieces of a cloud that is one object.

    The voxels of the density test that hold a kept point are split into 26-connected pieces (a
    compiled flood fill, :func:`~screwmetric.geometry.voxels.piece_sizes`: on a small grid three
    times faster than scipy.ndimage's ``label`` on the voxel block, with the same pieces); a kept
    point is detached when its piece holds fewer than :data:`COMPONENT_FRACTION` of the largest
    piece's points. An object's seen surface is one piece (or a few large ones); the density test
    keeps a tight clump of strays, this does not.

    Args:
        density: The cloud's density test.
        keep: The points that passed it, shape (N,).

    Returns:
        Shape (N,), ``True`` for a kept point of a small piece.
    """
    if not keep.any():
        return np.zeros(keep.shape[0], dtype=bool)
    sizes = piece_sizes(density.voxel_index, keep, density.grid_shape)
    return np.asarray(keep & (sizes < COMPONENT_FRACTION * sizes.max()))


#: Points less than this above the cloud's lowest are at the support's level, metres.
SUPPORT_LEVEL = 0.005
#: Cell edge of the footprint the support-level points must lie under, metres.
FOOTPRINT_CELL = 0.005


@compiled
def _off_footprint(
    height: Array, kept: NDArray[np.bool_], column: NDArray[np.int64], n0: int, n1: int, margin: float
) -> NDArray[np.bool_]:  # pragma: no cover - compiled
    """The kept points below ``level`` off the footprint of the kept points at or above it.

    ``level`` is the third lowest kept height plus ``margin`` (found in the first pass, three
    running minima). A point's footprint cell is ``column`` (flat in ``n0 x n1``); the footprint
    is grown by one cell (a 3 x 3 dilation) before the low points are judged.
    """
    low = np.array([np.inf, np.inf, np.inf])  # the three lowest kept heights, in order
    for k in range(height.shape[0]):
        if kept[k] and height[k] < low[2]:
            h = height[k]
            if h < low[0]:
                low[2], low[1], low[0] = low[1], low[0], h
            elif h < low[1]:
                low[2], low[1] = low[1], h
            else:
                low[2] = h
    level = low[2] + margin
    out = np.zeros(height.shape[0], np.bool_)
    footprint = np.zeros(n0 * n1, np.bool_)
    any_low = False
    for k in range(height.shape[0]):
        if kept[k]:
            if height[k] < level:
                any_low = True
            else:
                footprint[column[k]] = True
    if not any_low or not footprint.any():
        return out
    grown = np.zeros(n0 * n1, np.bool_)  # the footprint grown by one cell (a 3 x 3 dilation)
    for f in range(n0 * n1):
        if footprint[f]:
            i, j = f // n1, f % n1
            for a in range(max(i - 1, 0), min(i + 2, n0)):
                for b in range(max(j - 1, 0), min(j + 2, n1)):
                    grown[a * n1 + b] = True
    for k in range(height.shape[0]):
        if kept[k] and height[k] < level and not grown[column[k]]:
            out[k] = True
    return out


def off_footprint(
    points: Array, up: Array, density: Density | None = None, keep: NDArray[np.bool_] | None = None
) -> NDArray[np.bool_]:
    """Points at the support's level that lie outside the footprint of the object above it.

    A cloud's lowest points are where the object meets its support, and the mask bleeds a little
    onto the table there; but flying pixels also land on the table behind the object, and at the
    table's level they touch the object's bleed ring, so no density or connectivity test tells
    them apart. The points less than :data:`SUPPORT_LEVEL` above the cloud's lowest (the 3rd
    lowest, strays aside) are kept only under the footprint of the points above them: the cells
    (:data:`FOOTPRINT_CELL`) those occupy on the plane normal to ``up``, grown by one cell.

    Args:
        points: Shape (N, 3), metres.
        up: Unit up direction, shape (3,).
        density: The density test of exactly these points: when ``up`` is the frame's z (the usual
            case), its voxels give the footprint's cells without binning the points again.
        keep: The points still in the cloud, shape (N,) (all when ``None``): only they make the
            footprint and the support level, and only they are judged.

    Returns:
        Shape (N,), ``True`` for a support-level point off the footprint.
    """
    out = np.zeros(points.shape[0], dtype=bool)
    kept = np.ones(points.shape[0], dtype=bool) if keep is None else keep
    if np.count_nonzero(kept) < 10:
        return out
    height = points @ up
    if density is not None and abs(float(up[2])) > 1.0 - 1e-9 and density.voxel_index.shape[0] == points.shape[0]:
        column = density.voxel_index // density.grid_shape[2]  # the voxel's (x, y) column, flat
        shape = density.grid_shape[:2]
    else:
        u = cross(up, np.array([1.0, 0.0, 0.0] if abs(up[0]) < 0.9 else [0.0, 1.0, 0.0]))
        u /= np.linalg.norm(u)
        v = cross(up, u)
        plane = np.stack([points @ u, points @ v]).T  # (N, 2), by column
        cells = np.floor((plane - plane.min(axis=0)) / FOOTPRINT_CELL).astype(np.int64) + 1
        shape = (int(cells[:, 0].max()) + 2, int(cells[:, 1].max()) + 2)
        column = cells[:, 0] * shape[1] + cells[:, 1]
    return _off_footprint(height, kept, column, shape[0], shape[1], SUPPORT_LEVEL)
