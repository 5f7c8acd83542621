"""The compiled loops of the outlier filter against brute force and scipy.ndimage."""

import numpy as np
import pytest
from scipy.ndimage import binary_dilation, label

from screwmetric.geometry.outliers import (
    COMPONENT_FRACTION,
    _median,
    density_outliers,
    detached_pieces,
    neighbourhood_density,
    off_footprint,
)


def _clumped_cloud(seed):
    rng = np.random.default_rng(seed)
    face = np.column_stack([rng.uniform(0, 0.1, 4000), rng.uniform(0, 0.1, 4000), rng.normal(0, 0.001, 4000)])
    clumps = [c + rng.normal(0, 0.002, (n, 3)) for c, n in (((0.05, 0.05, 0.03), 60), ((0.13, 0.02, 0.0), 40))]
    return np.asfortranarray(np.vstack([face, *clumps]))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_detached_pieces_are_scipy_labels_small_pieces(seed):
    density = neighbourhood_density(_clumped_cloud(seed))
    keep = ~density_outliers(density)
    occupied = np.zeros(int(np.prod(density.grid_shape)), dtype=bool)
    occupied[density.voxel_index[keep]] = True
    labels, _ = label(occupied.reshape(density.grid_shape), structure=np.ones((3, 3, 3), dtype=bool))
    point_labels = labels.reshape(-1)[density.voxel_index]
    sizes = np.bincount(point_labels[keep])
    expected = keep & (sizes[point_labels] < COMPONENT_FRACTION * sizes[1:].max())
    got = detached_pieces(density, keep)
    np.testing.assert_array_equal(got, expected)
    assert got[-100:].sum() >= 60  # the clumps go


def test_off_footprint_is_scipy_dilations_complement():
    rng = np.random.default_rng(3)
    box = rng.uniform([0.0, 0.0, 0.0], [0.06, 0.04, 0.1], (3000, 3))
    table = np.column_stack([rng.uniform(-0.05, 0.11, 500), rng.uniform(-0.05, 0.09, 500), rng.uniform(0, 0.004, 500)])
    points = np.asfortranarray(np.vstack([box, table]))
    up = np.array([0.0, 0.0, 1.0])
    density = neighbourhood_density(points)
    got = off_footprint(points, up, density)
    height = points[:, 2]
    low = height < np.partition(height, 2)[2] + 0.005
    column = density.voxel_index // density.grid_shape[2]
    footprint = np.zeros(density.grid_shape[0] * density.grid_shape[1], dtype=bool)
    footprint[column[~low]] = True
    grown = binary_dilation(footprint.reshape(density.grid_shape[:2]), structure=np.ones((3, 3), bool)).reshape(-1)
    np.testing.assert_array_equal(got, low & ~grown[column])
    assert got[3000:].sum() > 300  # most of the table's points lie off the box's footprint


@pytest.mark.parametrize("n", [1, 2, 7, 500, 5001])
def test_median_by_counting_is_numpys(n):
    rng = np.random.default_rng(n)
    values = rng.integers(0, 40, n)  # many ties, zeros among them
    assert _median(values) == float(np.median(values))
    assert _median(np.zeros(0, dtype=np.int64)) == 0.0


def test_off_footprint_takes_its_level_from_the_kept_points_only():
    rng = np.random.default_rng(4)
    box = rng.uniform([0.0, 0.0, 0.02], [0.06, 0.04, 0.1], (3000, 3))
    ring = np.column_stack(
        [rng.uniform(-0.02, 0.08, 300), rng.uniform(-0.02, 0.06, 300), rng.uniform(0.02, 0.024, 300)]
    )
    sunk = np.column_stack([rng.uniform(0.0, 0.06, 5), rng.uniform(0.0, 0.04, 5), np.full(5, -0.05)])  # not kept
    points = np.asfortranarray(np.vstack([box, ring, sunk]))
    keep = np.ones(points.shape[0], dtype=bool)
    keep[-5:] = False
    up = np.array([0.0, 0.0, 1.0])
    got = off_footprint(points, up, neighbourhood_density(points), keep)
    # the level is the 3rd lowest kept height + 5 mm: the ring's, not the sunk points' (which would judge none)
    height = points[:, 2]
    level = np.sort(height[keep])[2] + 0.005
    assert not got[-5:].any()
    assert got[3000:3300].sum() > 100
    assert not got[:3000][height[:3000] >= level].any()
