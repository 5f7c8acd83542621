"""Constant-time box queries against the cloud: a voxel occupancy grid with an integral volume.

In the object frame {O} the hand's boxes are axis-aligned for every approach the planner tries
(approach along +-x or -z, closing along y), so "does any cloud point lie in this hand box?" is a
box query. The cloud (in {O}) is binned once into voxels; a 3-D summed-area table then answers
any box in 8 look-ups. The query covers every voxel the box touches, so it is conservative: a
point inside the box is always found, and a point up to one voxel outside may count too.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from screwmetric.compiled import columns, compiled

Array = NDArray[np.float64]


@compiled
def _integral_volume(
    x: Array, y: Array, z: Array, lower: Array, size: Array, counts: NDArray[np.int64]
) -> NDArray[np.int32]:  # pragma: no cover - compiled
    """The summed-area table of the points' voxel counts, shape ``counts + 1`` (a zero first layer).

    Each point falls in voxel ``floor((p - lower) / size)``, clipped into the grid; then three
    running sums, one along each axis.
    """
    n0, n1, n2 = counts[0], counts[1], counts[2]
    table = np.zeros((n0 + 1, n1 + 1, n2 + 1), np.int32)
    for k in range(x.shape[0]):
        i = min(max(int(np.floor((x[k] - lower[0]) / size[0])), 0), n0 - 1)
        j = min(max(int(np.floor((y[k] - lower[1]) / size[1])), 0), n1 - 1)
        m = min(max(int(np.floor((z[k] - lower[2]) / size[2])), 0), n2 - 1)
        table[i + 1, j + 1, m + 1] += 1
    for i in range(1, n0 + 1):
        for j in range(1, n1 + 1):
            for m in range(1, n2 + 1):
                table[i, j, m] += table[i - 1, j, m]
    for i in range(1, n0 + 1):
        for j in range(1, n1 + 1):
            for m in range(1, n2 + 1):
                table[i, j, m] += table[i, j - 1, m]
    for i in range(1, n0 + 1):
        for j in range(1, n1 + 1):
            for m in range(1, n2 + 1):
                table[i, j, m] += table[i, j, m - 1]
    return table


class OccupancyGrid:
    """Voxel occupancy of a cloud inside a box, with O(1) box queries.

    The voxels tile ``[lower, upper]`` exactly (about ``voxel`` on a side, adjusted so that their
    planes fall on the box's faces), so a hand box that stays outside the object's box touches no
    voxel even when it passes a few millimetres from a face.

    Args:
        points: Cloud in {O}, shape (N, 3), metres, inside ``[lower, upper]`` (clipped otherwise).
        lower: Lower corner of the region, shape (3,).
        upper: Upper corner, shape (3,).
        voxel: Wanted voxel edge, metres.
    """

    def __init__(self, points: Array, lower: Array, upper: Array, voxel: float = 0.004) -> None:
        self.lower = np.asarray(lower, dtype=np.float64)
        span = np.maximum(np.asarray(upper, dtype=np.float64) - self.lower, 1e-9)
        self.counts = np.maximum(np.ceil(span / voxel).astype(np.int64), 1)
        self.size = span / self.counts
        # integral[i, j, k] = points in voxels [0, i) x [0, j) x [0, k) (int32: a cloud has < 2^31 points)
        x, y, z = columns(points)
        self.integral = _integral_volume(
            x,
            y,
            z,
            self.lower,
            self.size,
            self.counts,
        )

    def count_in_boxes(self, lo: Array, hi: Array) -> NDArray[np.int64]:
        """Points in the voxels each box ``[lo_i, hi_i]`` touches; ``lo``, ``hi`` shape (M, 3) in {O}.

        Returns:
            Shape (M,).
        """
        i0 = np.clip(np.floor((np.asarray(lo) - self.lower) / self.size).astype(np.int64), 0, self.counts)
        i1 = np.clip(np.ceil((np.asarray(hi) - self.lower) / self.size).astype(np.int64), 0, self.counts)
        empty = np.any(i1 <= i0, axis=1)
        s = self.integral
        a0, b0, c0 = i0.T
        a1, b1, c1 = i1.T
        total = (
            s[a1, b1, c1]
            - s[a0, b1, c1]
            - s[a1, b0, c1]
            - s[a1, b1, c0]
            + s[a0, b0, c1]
            + s[a0, b1, c0]
            + s[a1, b0, c0]
            - s[a0, b0, c0]
        )
        return np.where(empty, 0, total)

    def count_in_box(self, lo: Array, hi: Array) -> int:
        """Points in the voxels that the box ``[lo, hi]`` ({O}, metres) touches."""
        return int(self.count_in_boxes(np.asarray(lo)[None], np.asarray(hi)[None])[0])
