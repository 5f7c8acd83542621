"""Points in a voxel grid: each point's 3 x 3 x 3 neighbourhood count, and the grid's 26-connected pieces.

The outlier filter's two counts (:mod:`screwmetric.geometry.outliers`), as compiled loops
(:mod:`screwmetric.compiled`). The grid spans the cloud's robust range with one layer of padding
voxels, and a voxel is a flat index ``(i s1 + j) s2 + m`` into its ``s0 x s1 x s2`` cells. Two
forms of each loop give the same numbers:

* **dense**: an array over every cell of the grid. Fast while the grid is small.
* **compact**: only the occupied voxels, sorted by flat index, each with the positions of its
  occupied neighbours (a sweep over the sorted keys, one cursor per neighbouring row). A cloud
  whose strays reach a metre out (flying pixels against the background) spans millions of cells
  at 5 mm and occupies a few thousand; the dense arrays of 4 million cells are filled and paged
  in on every call.

``bench/voxel_forms.py`` times both on the filter's work (density test and pieces, 2026-12-21):
a compact 20,000-point box (95,400 voxels) dense 3.5-3.7 ms, compact 6.2-6.7 ms; an 8,000-point
box with strays a metre out (4.2 million voxels) dense 67-75 ms, compact 2.3 ms.
The dense form runs up to :data:`DENSE_CELLS` cells, the compact one beyond; both are tested
against brute force (tests/screwmetric/geometry/test_voxels.py).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from screwmetric.compiled import columns, compiled

Array = NDArray[np.float64]

#: Grids of at most this many cells (padding included) are counted on a dense array; larger
#: ones on their occupied voxels alone (about where the two cost the same here).
DENSE_CELLS = 300_000


@compiled
def _voxels(
    x: Array, y: Array, z: Array, lower: Array, inv_voxel: float, dims: NDArray[np.int64]
) -> tuple[NDArray[np.int64], NDArray[np.bool_], NDArray[np.int64]]:  # pragma: no cover - compiled
    """Each point's voxel ``(i, j, m)`` (clipped into the padding), whether it is in the padding, and its flat index."""
    s0, s1, s2 = dims[0] + 2, dims[1] + 2, dims[2] + 2
    n = x.shape[0]
    flat = np.empty(n, np.int64)
    outside = np.empty(n, np.bool_)
    ijk = np.empty((n, 3), np.int64)
    for k in range(n):
        i = int(np.floor(min(max((x[k] - lower[0]) * inv_voxel, -1.0), float(dims[0])))) + 1
        j = int(np.floor(min(max((y[k] - lower[1]) * inv_voxel, -1.0), float(dims[1])))) + 1
        m = int(np.floor(min(max((z[k] - lower[2]) * inv_voxel, -1.0), float(dims[2])))) + 1
        ijk[k, 0], ijk[k, 1], ijk[k, 2] = i, j, m
        flat[k] = (i * s1 + j) * s2 + m
        outside[k] = i == 0 or j == 0 or m == 0 or i == s0 - 1 or j == s1 - 1 or m == s2 - 1
    return ijk, outside, flat


@compiled
def _occupied(
    flat: NDArray[np.int64], use: NDArray[np.bool_], order: NDArray[np.int64]
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:  # pragma: no cover - compiled
    """The voxels of the points in ``use``: ``(keys, slot, held)``.

    ``keys`` the sorted unique flat indices, ``slot`` each point's position among them (-1: not
    used), ``held`` the points in each. ``order`` sorts ``flat`` (numpy's ``argsort``, four times
    faster than numba's here; the order among equal keys does not matter).
    """
    n = flat.shape[0]
    keys = np.empty(n, np.int64)
    slot = np.full(n, -1, np.int64)
    held = np.zeros(n, np.int64)
    v = 0
    for t in range(n):
        k = order[t]
        if not use[k]:
            continue
        if v == 0 or keys[v - 1] != flat[k]:
            keys[v] = flat[k]
            v += 1
        slot[k] = v - 1
        held[v - 1] += 1
    return keys[:v], slot, held[:v]


@compiled
def _neighbours(
    keys: NDArray[np.int64], s0: int, s1: int, s2: int
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:  # pragma: no cover - compiled
    """For each occupied voxel (sorted ``keys``), where the occupied voxels of its 3 x 3 x 3 block are, itself included.

    CSR: voxel ``p``'s are ``found[start[p]:start[p + 1]]``. The block's nine rows along the last
    axis each hold at most three keys in a window that only moves forward as ``p`` does, so one
    cursor a row sweeps the keys once.
    """
    v = keys.shape[0]
    plane = s1 * s2
    start = np.zeros(v + 1, np.int64)
    found = np.empty(27 * v, np.int64)
    cursors = np.zeros(9, np.int64)
    q = 0
    for p in range(v):
        f = keys[p]
        i, rest = f // plane, f % plane
        j, c = rest // s2, rest % s2
        r = 0
        for a in range(i - 1, i + 2):
            for b in range(j - 1, j + 2):
                if 0 <= a < s0 and 0 <= b < s1:
                    row = (a * s1 + b) * s2
                    lo, hi = row + max(c - 1, 0), row + min(c + 1, s2 - 1)
                    cur = cursors[r]
                    while cur < v and keys[cur] < lo:
                        cur += 1
                    cursors[r] = cur
                    while cur < v and keys[cur] <= hi:
                        found[q] = cur
                        q += 1
                        cur += 1
                r += 1
        start[p + 1] = q
    return start, found[:q]


@compiled
def _dense_counts(
    ijk: NDArray[np.int64], outside: NDArray[np.bool_], flat: NDArray[np.int64], dims: NDArray[np.int64]
) -> NDArray[np.int64]:  # pragma: no cover - compiled
    """The neighbourhood counts on a dense grid: one pass bins the points, one sums each occupied voxel's 27 once."""
    s0, s1, s2 = dims[0] + 2, dims[1] + 2, dims[2] + 2
    n = flat.shape[0]
    grid = np.zeros(s0 * s1 * s2, np.int32)
    for k in range(n):
        if not outside[k]:  # the padding stays empty
            grid[flat[k]] += 1
    counts = np.empty(n, np.int64)
    plane, row = s1 * s2, s2
    summed = np.full(s0 * s1 * s2, -1, np.int64)  # an inner voxel's 27-voxel sum, once it is known
    for k in range(n):
        f = flat[k]
        if not outside[k]:  # an inner voxel: its 26 neighbours are all in the grid
            total = summed[f]
            if total < 0:
                total = 0
                for a in (f - plane, f, f + plane):
                    for b in (a - row, a, a + row):
                        total += grid[b - 1] + grid[b] + grid[b + 1]
                summed[f] = total
            counts[k] = total
            continue
        i, j, m = ijk[k, 0], ijk[k, 1], ijk[k, 2]
        total = 0
        for a in range(max(i - 1, 0), min(i + 2, s0)):
            for b in range(max(j - 1, 0), min(j + 2, s1)):
                for c in range(max(m - 1, 0), min(m + 2, s2)):
                    total += grid[(a * s1 + b) * s2 + c]
        counts[k] = total
    return counts


@compiled
def _compact_counts(
    ijk: NDArray[np.int64],
    outside: NDArray[np.bool_],
    flat: NDArray[np.int64],
    dims: NDArray[np.int64],
    order: NDArray[np.int64],
) -> NDArray[np.int64]:  # pragma: no cover - compiled
    """:func:`_dense_counts`' counts on the occupied voxels alone (module docstring; ``order`` sorts ``flat``)."""
    s0, s1, s2 = dims[0] + 2, dims[1] + 2, dims[2] + 2
    keys, slot, held = _occupied(flat, ~outside, order)  # the padding holds no point's count
    start, found = _neighbours(keys, s0, s1, s2)
    summed = np.zeros(keys.shape[0], np.int64)
    for p in range(keys.shape[0]):
        for t in range(start[p], start[p + 1]):
            summed[p] += held[found[t]]
    counts = np.empty(flat.shape[0], np.int64)
    for k in range(flat.shape[0]):
        if slot[k] >= 0:
            counts[k] = summed[slot[k]]
            continue
        i, j, m = ijk[k, 0], ijk[k, 1], ijk[k, 2]  # in the padding: its neighbours inside the grid
        total = 0
        for a in range(max(i - 1, 0), min(i + 2, s0)):
            for b in range(max(j - 1, 0), min(j + 2, s1)):
                for c in range(max(m - 1, 0), min(m + 2, s2)):
                    key = (a * s1 + b) * s2 + c
                    at = np.searchsorted(keys, key)
                    if at < keys.shape[0] and keys[at] == key:
                        total += held[at]
        counts[k] = total
    return counts


def neighbourhood_counts(
    points: Array, lower: Array, span: Array, voxel: float
) -> tuple[NDArray[np.int64], NDArray[np.bool_], NDArray[np.int64], tuple[int, int, int]]:
    """Points in each point's 3 x 3 x 3 voxel neighbourhood, and which lie outside the grid.

    The grid spans ``[lower, lower + span]`` in voxels of edge ``voxel``, with one layer of
    padding voxels; a point outside the grid is clipped into the padding, the padding holds no
    point's count, and those points are flagged. Compiled loops: one pass bins the points, then
    each occupied voxel's 27 are summed once (its points share the sum), on a dense grid up to
    :data:`DENSE_CELLS` cells, else on the occupied voxels alone (module docstring).

    Returns:
        ``(counts, outside, voxel_index, shape)``: per point its neighbourhood count, whether it
        is outside, and its voxel's flat index in the grid of ``shape`` (padding included).
    """
    dims = np.ceil(span / voxel).astype(np.int64)
    shape = (int(dims[0]) + 2, int(dims[1]) + 2, int(dims[2]) + 2)
    x, y, z = columns(points)
    ijk, outside, flat = _voxels(x, y, z, np.asarray(lower, dtype=np.float64), 1.0 / voxel, dims)
    if int(np.prod(shape)) <= DENSE_CELLS:
        counts = _dense_counts(ijk, outside, flat, dims)
    else:
        counts = _compact_counts(ijk, outside, flat, dims, np.argsort(flat))
    return counts, outside, flat, shape


@compiled
def _sizes(
    label: NDArray[np.int64], at: NDArray[np.int64], keep: NDArray[np.bool_], pieces: int
) -> NDArray[np.int64]:  # pragma: no cover - compiled
    """Per point, the kept points of its piece ``label[at[k]]`` (0 where not kept)."""
    points = np.zeros(pieces + 1, np.int64)
    for k in range(at.shape[0]):
        if keep[k]:
            points[label[at[k]]] += 1
    sizes = np.zeros(at.shape[0], np.int64)
    for k in range(at.shape[0]):
        if keep[k]:
            sizes[k] = points[label[at[k]]]
    return sizes


@compiled
def _dense_pieces(
    index: NDArray[np.int64], keep: NDArray[np.bool_], s0: int, s1: int, s2: int
) -> NDArray[np.int64]:  # pragma: no cover - compiled
    """Per point, the kept points of its 26-connected piece of occupied voxels (0 where not kept).

    On the dense grid. A flood fill: from each kept point's voxel not yet in a piece, a stack walks the occupied
    voxels among each voxel's 26 neighbours (bounds checked only for the grid's padding layer).
    """
    size, plane = s0 * s1 * s2, s1 * s2
    label = np.full(size, -2, np.int64)  # -2: no kept point, -1: not yet in a piece, else the piece
    for k in range(index.shape[0]):
        if keep[k]:
            label[index[k]] = -1
    offsets = np.empty(26, np.int64)
    q = 0
    for di in range(-1, 2):
        for dj in range(-1, 2):
            for dc in range(-1, 2):
                if di != 0 or dj != 0 or dc != 0:
                    offsets[q] = di * plane + dj * s2 + dc
                    q += 1
    stack = np.empty(index.shape[0] + 1, np.int64)
    pieces = 0
    for k in range(index.shape[0]):
        if not keep[k] or label[index[k]] != -1:
            continue
        label[index[k]] = pieces
        stack[0], top = index[k], 1
        while top > 0:
            top -= 1
            f = stack[top]
            i, rest = f // plane, f % plane
            j, c = rest // s2, rest % s2
            inner = 0 < i < s0 - 1 and 0 < j < s1 - 1 and 0 < c < s2 - 1
            for o in range(26):
                g = f + offsets[o]
                if not inner:
                    if g < 0 or g >= size:
                        continue
                    gi, grest = g // plane, g % plane
                    if abs(gi - i) > 1 or abs(grest // s2 - j) > 1 or abs(grest % s2 - c) > 1:
                        continue
                if label[g] == -1:
                    label[g] = pieces
                    stack[top] = g
                    top += 1
        pieces += 1
    return _sizes(label, index, keep, pieces)


@compiled
def _compact_pieces(
    index: NDArray[np.int64], keep: NDArray[np.bool_], s0: int, s1: int, s2: int, order: NDArray[np.int64]
) -> NDArray[np.int64]:  # pragma: no cover - compiled
    """:func:`_dense_pieces` on the voxels holding a kept point alone (module docstring; ``order`` sorts ``index``)."""
    keys, slot, _ = _occupied(index, keep, order)
    start, found = _neighbours(keys, s0, s1, s2)
    label = np.full(keys.shape[0], -1, np.int64)  # -1: not yet in a piece, else the piece
    stack = np.empty(keys.shape[0] + 1, np.int64)
    pieces = 0
    for k in range(index.shape[0]):
        if not keep[k] or label[slot[k]] != -1:
            continue
        label[slot[k]] = pieces
        stack[0], top = slot[k], 1
        while top > 0:
            top -= 1
            p = stack[top]
            for t in range(start[p], start[p + 1]):
                g = found[t]
                if label[g] == -1:
                    label[g] = pieces
                    stack[top] = g
                    top += 1
        pieces += 1
    return _sizes(label, slot, keep, pieces)


def piece_sizes(index: NDArray[np.int64], keep: NDArray[np.bool_], shape: tuple[int, int, int]) -> NDArray[np.int64]:
    """Per point, the kept points of its 26-connected piece of the voxels holding a kept point.

    Args:
        index: Each point's voxel, a flat index into ``shape``, shape (N,).
        keep: The points that count, shape (N,).
        shape: The grid ``(s0, s1, s2)``, padding included.

    Returns:
        Shape (N,); 0 where not kept.
    """
    if int(np.prod(shape)) <= DENSE_CELLS:
        return np.asarray(_dense_pieces(index, keep, *shape))
    return np.asarray(_compact_pieces(index, keep, *shape, np.argsort(index)))
