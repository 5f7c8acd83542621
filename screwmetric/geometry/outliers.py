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

from screwmetric.geometry.vectors import cross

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


def _neighbourhood_counts(
    points: Array, lower: Array, span: Array, voxel: float
) -> tuple[NDArray[np.int64], NDArray[np.bool_], NDArray[np.int64], tuple[int, int, int]]:
    """Points in each point's 3 x 3 x 3 voxel neighbourhood, and which lie outside the grid.

    The grid spans ``[lower, lower + span]`` in voxels of edge ``voxel``, with one layer of
    padding voxels; a point outside the grid is clipped into the padding, the padding is emptied
    before the neighbourhood sums, and those points are flagged.

    Returns:
        ``(counts, outside, voxel_index, shape)``: per point its neighbourhood count, whether it
        is outside, and its voxel's flat index in the grid of ``shape`` (padding included).
    """
    dims = np.ceil(span / voxel).astype(np.int64)
    shape = (int(dims[0]) + 2, int(dims[1]) + 2, int(dims[2]) + 2)
    scaled = (points - lower) * (1.0 / voxel)
    np.clip(scaled, -1.0, dims.astype(np.float64), out=scaled)
    idx = np.floor(scaled).astype(np.int64) + 1
    flat = (idx[:, 0] * shape[1] + idx[:, 1]) * shape[2] + idx[:, 2]
    padding = np.ones(shape, dtype=bool)
    padding[1:-1, 1:-1, 1:-1] = False
    outside = padding.reshape(-1)[flat]
    grid = np.bincount(flat, minlength=shape[0] * shape[1] * shape[2]).astype(np.int32).reshape(shape)
    grid[0], grid[-1], grid[:, 0], grid[:, -1], grid[:, :, 0], grid[:, :, -1] = 0, 0, 0, 0, 0, 0
    summed = grid.copy()  # separable 3-box sum; the padding is empty, so the borders need no care
    summed[1:] += grid[:-1]
    summed[:-1] += grid[1:]
    grid = summed.copy()
    summed[:, 1:] += grid[:, :-1]
    summed[:, :-1] += grid[:, 1:]
    grid = summed.copy()
    summed[:, :, 1:] += grid[:, :, :-1]
    summed[:, :, :-1] += grid[:, :, 1:]
    grid = summed
    counts = np.asarray(grid.reshape(-1)[flat], dtype=np.int64)
    return counts, outside, flat, shape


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
    """``np.median`` of a short integer array by one sort (faster than its partition here); 0 when empty."""
    if values.size == 0:
        return 0.0
    ordered = np.sort(values)
    n = ordered.shape[0]
    return 0.5 * float(ordered[(n - 1) // 2] + ordered[n // 2])


def neighbourhood_density(points: Array) -> Density:
    """Neighbourhood counts on the finest of :data:`DENSITY_VOXELS` that sees the cloud's surface.

    The voxel is the finest whose median neighbourhood holds :data:`DENSITY_TARGET` points, so the
    counts mean the same on a dense 20,000-point capture and on a sparse 1,200-point one.

    Args:
        points: Shape (N, 3), metres, finite.
    """
    stride = max(1, points.shape[0] // _RANGE_SAMPLE)
    ordered = np.sort(points[::stride], axis=0)
    n = ordered.shape[0]
    lower = ordered[int(0.005 * (n - 1))] - RANGE_MARGIN
    upper = ordered[int(np.ceil(0.995 * (n - 1)))] + RANGE_MARGIN
    span = upper - lower
    none = np.zeros(points.shape[0], dtype=np.int64)
    result = Density(none, np.zeros(points.shape[0], dtype=bool), 0.0, 0.0, none, (1, 1, 1))
    for voxel in DENSITY_VOXELS:
        voxel = max(voxel, float(np.prod(span) / DENSITY_MAX_CELLS) ** (1.0 / 3.0))
        counts, outside, index, shape = _neighbourhood_counts(points, lower, span, voxel)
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

    The voxels of the density test that hold a kept point are split into 26-connected components
    (scipy.ndimage's ``label``); a kept point is detached when its component holds fewer than
    :data:`COMPONENT_FRACTION` of the largest component's points. An object's seen surface is one
    piece (or a few large ones); the density test keeps a tight clump of strays, this does not.

    Args:
        density: The cloud's density test.
        keep: The points that passed it, shape (N,).

    Returns:
        Shape (N,), ``True`` for a kept point of a small piece.
    """
    from scipy.ndimage import label

    out = np.zeros(keep.shape[0], dtype=bool)
    index = density.voxel_index[keep]
    if index.size == 0:
        return out
    occupied = np.zeros(int(np.prod(density.grid_shape)), dtype=bool)
    occupied[index] = True
    occupied = occupied.reshape(density.grid_shape)
    # label only the occupied voxels' bounding block (the grid's margins are empty): same labels
    block = []
    for axis in range(3):
        spans = np.flatnonzero(occupied.any(axis=tuple(a for a in range(3) if a != axis)))
        block.append(slice(int(spans[0]), int(spans[-1]) + 1))
    labels = np.zeros(density.grid_shape, dtype=np.int32)
    count = int(label(occupied[tuple(block)], structure=np.ones((3, 3, 3), dtype=bool), output=labels[tuple(block)]))
    if count <= 1:
        return out
    point_labels = labels.reshape(-1)[index]
    sizes = np.bincount(point_labels, minlength=count + 1)
    out[keep] = sizes[point_labels] < COMPONENT_FRACTION * sizes[1:].max()
    return out


#: Points less than this above the cloud's lowest are at the support's level, metres.
SUPPORT_LEVEL = 0.005
#: Cell edge of the footprint the support-level points must lie under, metres.
FOOTPRINT_CELL = 0.005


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
    from scipy.ndimage import binary_dilation

    out = np.zeros(points.shape[0], dtype=bool)
    kept = np.ones(points.shape[0], dtype=bool) if keep is None else keep
    if np.count_nonzero(kept) < 10:
        return out
    height = points @ up
    level = float(np.partition(height[kept], 2)[2]) + SUPPORT_LEVEL
    low = (height < level) & kept
    above = ~(height < level) & kept
    if not low.any() or not above.any():
        return out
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
    footprint = np.zeros(shape[0] * shape[1], dtype=bool)
    footprint[column[above]] = True
    footprint = binary_dilation(footprint.reshape(shape), structure=np.ones((3, 3), dtype=bool)).reshape(-1)
    out[low] = ~footprint[column[low]]
    return out
