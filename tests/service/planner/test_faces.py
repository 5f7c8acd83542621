import numpy as np

from screwmetric.geometry.grid import face_grid
from service.planner.faces import _project


def test_each_point_falls_in_the_cell_of_its_floor_clipped_into_the_grid():
    rng = np.random.default_rng(8)
    extents = np.array([0.16, 0.06, 0.21])
    grid = face_grid(extents, 0.01)
    points = rng.uniform(-0.6 * extents, 0.6 * extents, (3000, 3))  # some beyond the faces
    to_object = np.eye(4)
    to_object[:3, 3] = [0.001, -0.002, 0.003]
    local, cells, occupied = _project(grid, to_object, points)
    np.testing.assert_allclose(local, points + to_object[:3, 3])
    xs, zs = grid.xs, grid.zs
    for axis, nodes, column in ((0, xs, 0), (2, zs, 1)):
        expected = np.clip(np.floor((local[:, axis] - nodes[0]) / (nodes[1] - nodes[0])), 0, nodes.shape[0] - 2)
        np.testing.assert_array_equal(cells[:, column], expected.astype(int))
    filled = np.zeros((xs.shape[0] - 1, zs.shape[0] - 1), dtype=bool)
    filled[cells[:, 0], cells[:, 1]] = True
    np.testing.assert_array_equal(occupied, filled)
