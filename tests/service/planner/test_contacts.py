"""Finger contacts on the measured surface (service.planner.contacts) against known surfaces."""

import numpy as np
import pytest

from screwmetric.geometry.grid import face_grid
from service.planner.contacts import FaceCloud, cell_contacts
from service.planner.slopes import contacts_and_slopes


def project(local, grid):
    xs, zs = grid.xs, grid.zs
    ci = np.clip(np.floor((local[:, 0] - xs[0]) / (xs[1] - xs[0])).astype(np.int64), 0, len(xs) - 2)
    cj = np.clip(np.floor((local[:, 2] - zs[0]) / (zs[1] - zs[0])).astype(np.int64), 0, len(zs) - 2)
    return np.stack([ci, cj], axis=1)


def cylinder(rng, r=0.035, h=0.2, n=30000, noise=0.0005):
    """A vertical cylinder's side and top in {O} (axis z), the side seen all round."""
    theta = rng.uniform(0, 2 * np.pi, n)
    z = rng.uniform(-h / 2, h / 2, n)
    pts = np.stack([r * np.cos(theta), r * np.sin(theta), z], axis=1)
    return pts + rng.normal(0.0, noise, pts.shape)


def test_a_cylinders_contacts_lie_on_its_surface_not_on_its_box():
    rng = np.random.default_rng(0)
    r = 0.035
    local = cylinder(rng, r)
    half = np.array([r, r, 0.1])
    grid = face_grid(2 * half, 0.01)
    cells = np.array([[3, 10], [4, 10], [5, 10], [6, 10]])  # centres at x = -5, 5, 15 and 30 mm
    result = cell_contacts(FaceCloud(local, project(local, grid), grid.xs, grid.zs, half, 0.0005), cells)
    assert result.measured.all()
    # The oracle: the cylinder's surface over each cell's x range, y = sqrt(r^2 - x^2)
    x_lo, x_hi = grid.xs[cells[:, 0]], grid.xs[cells[:, 0] + 1]
    near = np.where(x_lo * x_hi < 0, 0.0, np.minimum(np.abs(x_lo), np.abs(x_hi)))
    far = np.maximum(np.abs(x_lo), np.abs(x_hi))
    for side in (0, 1):
        y = np.abs(result.contacts[:, side, 1])
        assert np.all(y <= np.sqrt(r**2 - near**2) + 1e-3) and np.all(y >= np.sqrt(np.maximum(r**2 - far**2, 0)) - 1e-3)
        centre = result.contacts[:3, side, 0]  # where the surface is flat enough, at the cell centre
        np.testing.assert_allclose(y[:3], np.sqrt(r**2 - centre**2), atol=1.5e-3)
    assert result.widths[3] < 2 * r - 0.02  # far off the axis the jaws close 2 cm inside the box


@pytest.mark.parametrize("sigma", [0.0005, 0.001, 0.002])
def test_a_noisy_faces_contact_is_its_centre_not_its_tail(sigma):
    rng = np.random.default_rng(1)
    half = np.array([0.08, 0.03, 0.105])
    n = 8000
    face = np.column_stack([rng.uniform(-0.08, 0.08, n), np.full(n, -0.03), rng.uniform(-0.105, 0.105, n)])
    top = np.column_stack([rng.uniform(-0.08, 0.08, n), rng.uniform(-0.03, 0.03, n), np.full(n, 0.105)])
    local = np.vstack([face, top]) + rng.normal(0.0, sigma, (2 * n, 3))
    grid = face_grid(2 * half, 0.01)
    cells = np.argwhere(np.ones((len(grid.xs) - 1, len(grid.zs) - 1), dtype=bool))
    result = cell_contacts(FaceCloud(local, project(local, grid), grid.xs, grid.zs, half, sigma), cells)
    y1 = result.contacts[result.measured[:, 0], 0, 1]
    assert np.median(y1) == pytest.approx(-0.03, abs=0.15 * sigma + 1e-4)
    top_row = cells[result.measured[:, 0], 1] == len(grid.zs) - 2  # the top face's points project here too
    assert np.median(y1[top_row]) == pytest.approx(-0.03, abs=0.5 * sigma + 2e-4)
    assert not result.measured[:, 1].any()  # the +y face is unseen: its contacts mirror the -y ones
    seen = result.measured[:, 0]
    np.testing.assert_allclose(result.contacts[seen, 1, 1], -result.contacts[seen, 0, 1])
    np.testing.assert_allclose(result.contacts[~seen, :, 1], np.tile([-0.03, 0.03], (int((~seen).sum()), 1)))


def test_a_cans_flank_whose_sides_are_unseen_is_measured_on_its_top_and_leans():
    """A can seen from above and in front: its flanks' sides are lost, its top disk is all seen.

    The top row's cells off the axis have no side point on either side, only the top disk's,
    whose rim is the can's section. The oracle is the circle: the outer columns' contacts lie on
    the chord ``sqrt(r^2 - x^2)`` over the cell (not on the box faces at ``+-r``), and the flank
    leans past a pad's friction (its tangent ``x / sqrt(r^2 - x^2)`` is over 0.6 there).
    """
    rng = np.random.default_rng(7)
    r, h, n = 0.0345, 0.1, 20000
    x = rng.uniform(-0.012, 0.012, n)  # the front wall, seen face-on near the axis only
    wall = np.column_stack([x, -np.sqrt(r**2 - x**2), rng.uniform(-h / 2, h / 2, n)])
    rho, phi = r * np.sqrt(rng.uniform(0, 1, n)), rng.uniform(0, 2 * np.pi, n)
    top = np.column_stack([rho * np.cos(phi), rho * np.sin(phi), np.full(n, h / 2)])
    local = np.vstack([wall, top]) + rng.normal(0.0, 0.0005, (2 * n, 3))
    half = np.array([r, r, h / 2])
    grid = face_grid(2 * half, 0.01)
    cells = np.array([[i, len(grid.zs) - 2] for i in range(len(grid.xs) - 1)])  # the top row
    face = FaceCloud(local, project(local, grid), grid.xs, grid.zs, half, 0.0005)
    contacts, slopes = contacts_and_slopes(face, cells)
    x_lo, x_hi = grid.xs[cells[:, 0]], grid.xs[cells[:, 0] + 1]
    near = np.where(x_lo * x_hi < 0, 0.0, np.minimum(np.abs(x_lo), np.abs(x_hi)))
    outer = near > 0.02  # the outermost columns, 24.6-34.5 mm off the axis
    assert outer.sum() == 2
    for side in (0, 1):
        y = np.abs(contacts.contacts[outer, side, 1])
        np.testing.assert_allclose(y, np.sqrt(r**2 - near[outer] ** 2), atol=1.5e-3)  # the chord at the inner edge
    assert contacts.measured[outer].all()
    flank = near > 0.014  # and the columns inside them, 14.8-24.6 mm off
    assert np.all(slopes[flank].max(axis=1) > 0.3)  # past a Panda pad's friction cone (mu 0.3)
    assert np.all(slopes[~flank].max(axis=1) < 0.3)


def test_a_flying_pixel_beyond_a_sparse_flank_does_not_pass_for_its_surface():
    """A can's flank seen nearly edge-on: a handful of points on the circle and one flying pixel.

    The case of a D415 capture (``tomato_soup_can-pivot_wall-1-01``): a cell 21-30 mm off the axis
    of a 33.5 mm can, six points on its wall and one at the silhouette, 34 mm out, the other side
    unseen. The 10th percentile of seven points is the outermost, the stray, and the layer within
    a band of it held the stray alone: the fingers were planned 68 mm apart where the can is 45 mm
    wide. The oracle is the circle: the contact lies on the chord ``sqrt(r^2 - x^2)`` over the
    cell's points, within the noise, on both sides (the unseen one mirrored).
    """
    rng = np.random.default_rng(11)
    r, h, sigma = 0.0335, 0.1, 0.0007
    half = np.array([r, r, h / 2])
    grid = face_grid(2 * half, 0.01)
    i = int(np.searchsorted(grid.xs, 0.025)) - 1  # the column 20-30 mm off the axis
    j = (len(grid.zs) - 1) // 2
    x_in = r - 0.004  # the band: points nearer the end faces do not count
    x = rng.uniform(grid.xs[i] + 0.001, min(grid.xs[i + 1], x_in) - 0.001, 6)
    wall = np.column_stack([x, np.sqrt(r**2 - x**2), np.full(6, grid.zs[j] + 0.005)])
    wall += rng.normal(0.0, sigma, wall.shape)
    stray = np.array([[0.026, 0.034, grid.zs[j] + 0.004]])  # between the silhouette and the background
    far = np.array([[0.024, -np.sqrt(r**2 - 0.024**2), grid.zs[j] + 0.006]])  # one point: that side unseen
    local = np.vstack([wall, stray, far])
    face = FaceCloud(local, project(local, grid), grid.xs, grid.zs, half, sigma)
    result = cell_contacts(face, np.array([[i, j]]))
    chord = np.sqrt(r**2 - x**2)
    assert result.measured[0].tolist() == [False, True]
    assert chord.min() - 3 * sigma < result.contacts[0, 1, 1] < chord.max() + 3 * sigma
    assert result.contacts[0, 0, 1] == -result.contacts[0, 1, 1]
    assert result.widths[0] < 2 * 0.029  # not the stray's 68 mm: inside a 58 mm chord


@pytest.mark.parametrize("seen_top", ["whole", "near half"])
def test_a_box_cell_seen_only_through_its_top_keeps_its_faces(seen_top):
    """A box whose side faces are unseen in the top row: its top reaches the faces, or only one.

    The oracle: the faces are flat at ``y = +-w/2``. A whole top reaches both faces; a top seen
    on its near half reaches the near face and stops at the mid-plane; neither is a section
    narrower than the box, so the top row keeps the box faces and nothing leans.
    """
    rng = np.random.default_rng(8)
    half = np.array([0.08, 0.03, 0.1])
    n = 12000
    low = np.column_stack([rng.uniform(-0.08, 0.08, n), np.full(n, -0.03), rng.uniform(-0.1, 0.085, n)])
    y_top = rng.uniform(-0.03, 0.03 if seen_top == "whole" else 0.002, n)
    top = np.column_stack([rng.uniform(-0.08, 0.08, n), y_top, np.full(n, 0.1)])
    local = np.vstack([low, top]) + rng.normal(0.0, 0.0005, (2 * n, 3))
    grid = face_grid(2 * half, 0.01)
    cells = np.array([[i, len(grid.zs) - 2] for i in range(len(grid.xs) - 1)])
    face = FaceCloud(local, project(local, grid), grid.xs, grid.zs, half, 0.0005)
    contacts, slopes = contacts_and_slopes(face, cells)
    assert not contacts.measured.any()  # no side point in the top row (the faces end 1.5 cm below it)
    np.testing.assert_array_equal(np.abs(contacts.contacts[:, :, 1]), 0.03)
    assert np.all(slopes.max(axis=1) < 0.3)


def test_the_outer_surface_is_the_median_of_each_cells_outer_layer():
    from service.planner.contacts import MIN_POINTS, OUTER_FRACTION, OUTER_SKIP, _side_surfaces

    rng = np.random.default_rng(6)
    n, n_x, n_z, band = 300, 8, 4, 0.004  # a few points a bucket: some sides go unmeasured
    x, z = rng.uniform(-0.05, 0.05, n), rng.uniform(-0.05, 0.05, n)
    y = rng.uniform(-0.05, 0.05, n)
    ci, cj = rng.integers(0, n_x, n), rng.integers(0, n_z, n)
    lookup = np.full(n_x * n_z, -1, dtype=np.int64)
    queried = rng.permutation(n_x * n_z)[:25]  # 7 cells not asked for
    lookup[queried] = np.arange(queried.shape[0])
    x_in, z_in = 0.045, 0.045  # points nearer the other faces do not count
    surfaces, seen, outermost = _side_surfaces(x, y, z, ci, cj, lookup, n_z, x_in, z_in, band)
    assert surfaces.shape == (queried.shape[0], 2) and seen.any() and not seen.all()
    inside = (np.abs(x) < x_in) & (np.abs(z) < z_in)
    for q, cell in enumerate(queried):
        mine = inside & (ci * n_z + cj == cell)
        for side, on_side in ((0, y < 0.0), (1, y > 0.0)):
            values = np.sort(np.abs(y[mine & on_side]))[::-1]  # outermost first
            assert outermost[q, side] == (values[0] if values.size else 0.0)
            if values.size < MIN_POINTS:
                assert not seen[q, side] and np.isnan(surfaces[q, side])
                continue
            skip = min(values.size - 1, max(OUTER_SKIP, int(np.floor(OUTER_FRACTION * (values.size - 1)))))
            anchor = values[skip]
            layer = values[values >= anchor - band - 1e-12]
            assert seen[q, side]
            assert surfaces[q, side] == pytest.approx(np.median(layer), abs=1e-12)
