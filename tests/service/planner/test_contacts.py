"""Finger contacts on the measured surface (service.planner.contacts) against known surfaces."""

import numpy as np
import pytest

from screwmetric.geometry.grid import face_grid
from service.planner.contacts import FaceCloud, cell_contacts, contacts_and_slopes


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


def test_a_cans_surface_leans_past_the_friction_cone_off_its_axis():
    rng = np.random.default_rng(2)
    r = 0.035
    local = cylinder(rng, r, n=40000)
    half = np.array([r, r, 0.1])
    grid = face_grid(2 * half, 0.01)
    cells = np.array([[i, 10] for i in range(len(grid.xs) - 1)])
    own, slopes = contacts_and_slopes(FaceCloud(local, project(local, grid), grid.xs, grid.zs, half, 0.0005), cells)
    alone = cell_contacts(FaceCloud(local, project(local, grid), grid.xs, grid.zs, half, 0.0005), cells)
    np.testing.assert_array_equal(own.contacts, alone.contacts)  # the same contacts as measured alone
    x = 0.5 * (grid.xs[cells[:, 0]] + grid.xs[cells[:, 0] + 1])
    # the oracle: dy/dx of y = sqrt(r^2 - x^2), over the 2 cm of a central difference
    lean = np.abs(x) / np.sqrt(r**2 - np.minimum(x**2, (0.9 * r) ** 2))
    centre = np.abs(x) <= 0.016
    np.testing.assert_allclose(slopes[centre].max(axis=1), lean[centre], atol=0.12)
    assert np.all(slopes[np.abs(x) >= 0.02].max(axis=1) > 0.3)  # past a Panda pad's friction cone
    assert np.all(slopes[np.abs(x) <= 0.005].max(axis=1) < 0.15)


def test_a_flat_noisy_face_does_not_lean():
    rng = np.random.default_rng(3)
    n = 20000
    face = np.column_stack([rng.uniform(-0.08, 0.08, n), np.full(n, -0.03), rng.uniform(-0.1, 0.1, n)])
    local = face + rng.normal(0.0, 0.001, face.shape)
    half = np.array([0.08, 0.03, 0.1])
    grid = face_grid(2 * half, 0.01)
    cells = np.argwhere(np.ones((len(grid.xs) - 1, len(grid.zs) - 1), dtype=bool))
    _, slopes = contacts_and_slopes(FaceCloud(local, project(local, grid), grid.xs, grid.zs, half, 0.001), cells)
    assert np.quantile(slopes[:, 0], 0.99) < 0.15


def test_a_cans_flank_seen_edge_on_still_leans():
    """A can seen from one side, its flanks lost to holes and flying pixels that pass for a flat far side.

    The oracle is the circle: its tangent at ``x`` leans ``x / sqrt(r^2 - x^2)``, past a Panda
    pad's friction (0.3) 10 and 20 mm off the axis of a 26 mm can. The flying pixels spread in
    depth behind the silhouette (between the can's edge and the background), so the far side's
    cells near the flanks look measured and flat; the convex section says otherwise.
    """
    rng = np.random.default_rng(4)
    r, n = 0.026, 8000
    x = rng.uniform(-0.016, 0.016, n)  # the near side, seen face-on; its grazing flanks are holes
    near = np.column_stack([x, -np.sqrt(r**2 - x**2), rng.uniform(-0.1, 0.1, n)])
    m = 3000
    flank = rng.choice([-1.0, 1.0], m) * rng.uniform(0.016, r, m)
    flying = np.column_stack([flank, rng.uniform(0.6 * r, r + 0.002, m), rng.uniform(-0.1, 0.1, m)])
    local = np.vstack([near, flying]) + rng.normal(0.0, 0.0005, (n + m, 3))
    half = np.array([r, r, 0.1])
    grid = face_grid(2 * half, 0.01)
    row = 10
    cells = np.array([[i, row] for i in range(len(grid.xs) - 1)])
    own, slopes = contacts_and_slopes(FaceCloud(local, project(local, grid), grid.xs, grid.zs, half, 0.0005), cells)
    centre = 0.5 * (grid.xs[cells[:, 0]] + grid.xs[cells[:, 0] + 1])
    tangent = np.abs(centre) / np.sqrt(r**2 - np.minimum(centre**2, (0.95 * r) ** 2))
    off_axis = np.abs(centre) >= 0.009
    assert np.all(tangent[off_axis] > 0.3)  # the oracle: none of these is antipodal within the cone
    assert np.all(slopes[off_axis].max(axis=1) > 0.3)
    assert np.all(slopes[~off_axis].max(axis=1) < 0.2)
    # the far side near the flanks is 'measured' from flying pixels: the reason the rule is needed
    flat_far = own.measured[off_axis, 1] & (np.abs(own.contacts[off_axis, 1, 1]) > 0.02)
    assert flat_far.any()


def test_the_outer_surface_is_the_median_of_each_cells_outer_layer():
    from service.planner.contacts import MIN_POINTS, OUTER_FRACTION, _side_surfaces

    rng = np.random.default_rng(6)
    n, n_x, n_z, band = 300, 8, 4, 0.004  # a few points a bucket: some sides go unmeasured
    x, z = rng.uniform(-0.05, 0.05, n), rng.uniform(-0.05, 0.05, n)
    y = rng.uniform(-0.05, 0.05, n)
    ci, cj = rng.integers(0, n_x, n), rng.integers(0, n_z, n)
    lookup = np.full(n_x * n_z, -1, dtype=np.int64)
    queried = rng.permutation(n_x * n_z)[:25]  # 7 cells not asked for
    lookup[queried] = np.arange(queried.shape[0])
    x_in, z_in = 0.045, 0.045  # points nearer the other faces do not count
    surfaces, seen = _side_surfaces(x, y, z, ci, cj, lookup, n_z, x_in, z_in, band)
    assert surfaces.shape == (queried.shape[0], 2) and seen.any() and not seen.all()
    inside = (np.abs(x) < x_in) & (np.abs(z) < z_in)
    for q, cell in enumerate(queried):
        mine = inside & (ci * n_z + cj == cell)
        for side, on_side in ((0, y < 0.0), (1, y > 0.0)):
            values = np.sort(np.abs(y[mine & on_side]))[::-1]  # outermost first
            if values.size < MIN_POINTS:
                assert not seen[q, side] and np.isnan(surfaces[q, side])
                continue
            anchor = values[int(np.floor(OUTER_FRACTION * (values.size - 1)))]
            layer = values[values >= anchor - band - 1e-12]
            assert seen[q, side]
            assert surfaces[q, side] == pytest.approx(np.median(layer), abs=1e-12)


def numpy_slopes(y, near_rows, centres, cells, pitch_x, pitch_z):
    """The slopes by whole-array numpy passes: the form the compiled ``_slopes`` replaced (its oracle)."""

    def lean(centre, before, after, pitch):
        central = (after - before) / (2.0 * pitch)
        forward = (after - centre) / pitch
        backward = (centre - before) / pitch
        slope = np.where(np.isfinite(central), central, np.where(np.isfinite(forward), forward, backward))
        return np.nan_to_num(np.abs(slope), nan=0.0)

    grid_rows = near_rows + 1
    inner = y[1:-1][:, grid_rows]  # (n_x, R, 2)
    along_x = lean(inner, y[:-2][:, grid_rows], y[2:][:, grid_rows], pitch_x)
    outward = np.abs(inner)
    crest = np.argmin(np.where(np.isfinite(outward), np.abs(centres)[:, None, None], np.inf), axis=0)
    has = np.isfinite(outward).any(axis=0)
    top = np.take_along_axis(outward, crest[None], axis=0)
    span = np.abs(centres[:, None, None] - centres[crest][None])
    with np.errstate(invalid="ignore", divide="ignore"):
        secant = np.where(span > 0.0, 2.0 * (top - outward) / np.where(span > 0.0, span, 1.0), 0.0)
    secant = np.where(np.isfinite(secant) & has[None], np.maximum(secant, 0.0), 0.0)
    column = np.arange(outward.shape[0])[:, None, None]
    right = np.where(column >= crest[None], secant, 0.0)
    left = np.where(column <= crest[None], secant, 0.0)
    convex = np.maximum(np.maximum.accumulate(right, axis=0), np.maximum.accumulate(left[::-1], axis=0)[::-1])
    propagated = np.maximum(along_x, convex)
    row_of = np.searchsorted(near_rows, cells[:, 1])
    i, j = cells[:, 0], cells[:, 1] + 1
    along_z = lean(y[i + 1, j], y[i + 1, j - 1], y[i + 1, j + 1], pitch_z)
    return np.maximum(propagated[cells[:, 0], row_of], along_z)


@pytest.mark.parametrize("seed", range(6))
def test_the_compiled_slopes_are_the_numpy_forms_bit_for_bit(seed):
    # Random measured surfaces with unmeasured cells (NaN): whole rows, single cells, a crest
    # tie at +-x, and rows where nothing was seen on one side
    from service.planner.contacts import _slopes

    rng = np.random.default_rng(seed)
    n_x, n_z = int(rng.integers(3, 12)), int(rng.integers(3, 20))
    y = np.full((n_x + 2, n_z + 2, 2), np.nan)
    inner = rng.normal(0.0, 0.01, (n_x, n_z, 2)) + np.array([-0.03, 0.03])
    inner[rng.random((n_x, n_z, 2)) < 0.3] = np.nan
    inner[:, int(rng.integers(n_z)), int(rng.integers(2))] = np.nan  # a row side with nothing measured
    y[1:-1, 1:-1] = inner
    pitch_x, pitch_z = float(rng.uniform(0.005, 0.02)), float(rng.uniform(0.005, 0.02))
    centres = (np.arange(n_x) - 0.5 * (n_x - 1)) * pitch_x  # symmetric: +-x ties for the crest when n_x is even
    cells = np.argwhere(rng.random((n_x, n_z)) < 0.5)
    rows = np.unique(cells[:, 1])
    near_rows = np.unique(np.concatenate([rows - 1, rows, rows + 1]))
    near_rows = near_rows[(near_rows >= 0) & (near_rows < n_z)]
    expected = numpy_slopes(y, near_rows, centres, cells, pitch_x, pitch_z)
    got = _slopes(y, near_rows, centres, cells[:, 0].copy(), cells[:, 1].copy(), pitch_x, pitch_z)
    np.testing.assert_array_equal(got, expected)
    assert (expected > 0).any()
