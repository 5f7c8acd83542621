"""The antipodal face grid against a hand-worked one."""

from __future__ import annotations

import numpy as np
import pytest

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.grid import all_cells, cell_centres, face_grid


def test_a_small_grid_by_hand():
    # a 2 x 6 x 1 cm box at 1 cm pitch: x nodes -1, 0, 1 cm; z nodes -0.5, 0.5 cm; faces at y = -+3 cm
    grid = face_grid([0.02, 0.06, 0.01], 0.01)
    assert grid.shape == (3, 2)
    np.testing.assert_allclose(grid.xs, [-0.01, 0.0, 0.01], atol=1e-15)
    np.testing.assert_allclose(grid.zs, [-0.005, 0.005], atol=1e-15)
    expected = [
        [[x, -0.03, z], [x, 0.03, z]] for x in (-0.01, 0.0, 0.01) for z in (-0.005, 0.005)
    ]  # row i * nz + j is (xs[i], zs[j])
    np.testing.assert_allclose(grid.contacts, expected, atol=1e-15)
    assert grid.normals.shape == (6, 2, 3)
    np.testing.assert_array_equal(grid.normals[:, 0], np.tile([0.0, 1.0, 0.0], (6, 1)))  # c_1 pushed towards +y
    np.testing.assert_array_equal(grid.normals[:, 1], np.tile([0.0, -1.0, 0.0], (6, 1)))
    grid.normals[0, 0, 1] = 5.0  # each grid owns its normals
    assert face_grid([0.02, 0.06, 0.01], 0.01).normals[0, 0, 1] == 1.0
    np.testing.assert_allclose(cell_centres(grid.xs, grid.zs, np.array([[1, 0]])), [[0.005, 0.0]], atol=1e-15)


@pytest.mark.parametrize(
    ("extents", "pitch"), [((0.1, 0.0, 0.1), 0.01), ((0.1, 0.05, 0.1), 0.0), ((0.1, np.nan, 0.1), 0.01)]
)
def test_bad_extents_or_pitch_are_refused(extents, pitch):
    with pytest.raises(InvalidInputError):
        face_grid(extents, pitch)


def test_all_cells_are_each_cell_once_ci_major_at_its_centre():
    grid = face_grid([0.05, 0.06, 0.03], 0.01)  # 5 x 3 cells
    ci, cj, centres = all_cells(grid.xs, grid.zs)
    np.testing.assert_array_equal(ci, np.repeat(np.arange(5), 3))
    np.testing.assert_array_equal(cj, np.tile(np.arange(3), 5))
    np.testing.assert_array_equal(centres, cell_centres(grid.xs, grid.zs, np.stack([ci, cj], axis=1)))
