"""The voxel grid's counts and pieces, in both forms (dense and compact), against brute force and scipy.ndimage."""

import numpy as np
import pytest
from scipy.ndimage import label

from screwmetric.geometry import voxels
from screwmetric.geometry.voxels import neighbourhood_counts, piece_sizes


@pytest.fixture(params=["dense", "compact"])
def form(request, monkeypatch):
    """Every grid counted on the dense array, or every grid on its occupied voxels alone."""
    monkeypatch.setattr(voxels, "DENSE_CELLS", 10**12 if request.param == "dense" else 0)
    return request.param


def _brute_counts(points, lower, span, voxel):
    dims = np.ceil(span / voxel).astype(int)
    shape = tuple(dims + 2)
    ijk = np.floor(np.clip((points - lower) / voxel, -1.0, dims)).astype(int) + 1
    is_out = np.any((ijk == 0) | (ijk == dims + 1), axis=1)
    near = np.all(np.abs(ijk[:, None, :] - ijk[None, :, :]) <= 1, axis=2)  # (N, N): within one voxel
    return (near & ~is_out[None, :]).sum(axis=1), is_out, np.ravel_multi_index(ijk.T, shape), shape


@pytest.mark.parametrize("spread", [0.08, 1.5])  # strays a few centimetres out, or a metre and a half
def test_neighbourhood_counts_are_the_brute_force_counts(form, spread):
    rng = np.random.default_rng(5)
    points = rng.uniform(0.0, 0.05, (600, 3))
    points[:20] = rng.uniform(-0.03, spread, (20, 3))  # some outside the grid: clipped into the padding
    lower, voxel = np.array([0.0, 0.0, 0.0]), 0.007
    span = np.array([0.05, 0.05, 0.05]) if spread < 1 else np.array([1.2, 1.0, 1.1])  # 170 x 143 x 158 cells
    counts, outside, flat, shape = neighbourhood_counts(points, lower, span, voxel)
    expected = _brute_counts(points, lower, span, voxel)
    np.testing.assert_array_equal(outside, expected[1])
    np.testing.assert_array_equal(flat, expected[2])
    assert shape == expected[3]
    np.testing.assert_array_equal(counts, expected[0])  # the padding holds no count


@pytest.mark.parametrize("seed", [0, 1])
def test_pieces_are_scipys_26_connected_labels(form, seed):
    rng = np.random.default_rng(seed)
    shape = (30, 25, 20)
    # blobs and single voxels, touching across faces, edges and corners
    cells = np.stack([rng.integers(1, s - 1, 400) for s in shape], axis=1)
    cells = np.concatenate([cells, cells + rng.integers(-1, 2, cells.shape)])
    index = np.ravel_multi_index(cells.T, shape)
    keep = rng.random(index.shape[0]) < 0.8
    occupied = np.zeros(int(np.prod(shape)), dtype=bool)
    occupied[index[keep]] = True
    labels, count = label(occupied.reshape(shape), structure=np.ones((3, 3, 3), dtype=bool))
    point_labels = labels.reshape(-1)[index]
    sizes = np.bincount(point_labels[keep], minlength=count + 1)
    expected = np.where(keep, sizes[point_labels], 0)
    np.testing.assert_array_equal(piece_sizes(index, keep, shape), expected)
    assert count > 10 and sizes[1:].max() > 20  # many pieces, some large


def test_the_two_forms_agree_on_a_cloud_with_far_strays():
    # a box's surface with flying pixels a metre behind it: the grid of millions of cells
    rng = np.random.default_rng(8)
    face = np.column_stack([rng.uniform(0, 0.1, 5000), rng.uniform(0, 0.1, 5000), rng.normal(0, 0.001, 5000)])
    strays = rng.uniform([-0.2, -0.2, -1.0], [1.2, 0.6, 0.3], (800, 3))
    points = np.asfortranarray(np.vstack([face, strays]))
    lower, span, voxel = points.min(axis=0) - 0.02, np.ptp(points, axis=0) + 0.04, 0.006
    keep = rng.random(points.shape[0]) < 0.9
    dense_cells = voxels.DENSE_CELLS
    try:
        results = []
        for limit in (10**12, 0):
            voxels.DENSE_CELLS = limit
            counts, outside, flat, shape = neighbourhood_counts(points, lower, span, voxel)
            results.append((counts, outside, flat, piece_sizes(flat, keep & ~outside, shape)))
    finally:
        voxels.DENSE_CELLS = dense_cells
    assert int(np.prod(shape)) > 10 * dense_cells  # the default takes the compact form here
    for a, b in zip(*results, strict=True):
        np.testing.assert_array_equal(a, b)
