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

Array = NDArray[np.float64]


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
        idx = np.clip(np.floor((points - self.lower) / self.size).astype(np.int64), 0, self.counts - 1)
        shape = tuple(int(c) for c in self.counts)
        flat = np.ravel_multi_index((idx[:, 0], idx[:, 1], idx[:, 2]), shape)
        occupancy = np.bincount(flat, minlength=int(np.prod(shape))).astype(np.int32).reshape(shape)
        # integral[i, j, k] = points in voxels [0, i) x [0, j) x [0, k) (int32: a cloud has < 2^31 points)
        integral = np.zeros(tuple(c + 1 for c in shape), dtype=np.int32)
        integral[1:, 1:, 1:] = occupancy.cumsum(0, dtype=np.int32).cumsum(1, dtype=np.int32).cumsum(2, dtype=np.int32)
        self.integral = integral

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
