"""How steeply the measured surface leans (service.planner.slopes), against known surfaces and the numpy form."""

import numpy as np
import pytest

from screwmetric.geometry.grid import face_grid
from service.planner.contacts import FaceCloud, cell_contacts
from service.planner.slopes import contacts_and_slopes
from tests.service.planner.test_contacts import cylinder, project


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
    from service.planner.slopes import _slopes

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


def _cup_row(rng, r, sparse_x, sparse_sides, sigma=0.0007):
    """A 65 mm cup's mid-height row seen face-on within 20 mm of its axis, plus a few sparse points.

    Both walls are seen densely for ``|x| < 20 mm``; ``sparse_x`` and ``sparse_sides`` (+-1) put
    single points on the circle farther out (the flank, seen edge-on by every view).
    """
    n = 6000
    x = rng.uniform(-0.020, 0.020, n)
    side = rng.choice([-1.0, 1.0], n)
    wall = np.column_stack([x, side * np.sqrt(r**2 - x**2), rng.uniform(-0.03, 0.03, n)])
    xs = np.asarray(sparse_x)
    sparse = np.column_stack([xs, np.asarray(sparse_sides) * np.sqrt(r**2 - xs**2), np.zeros(xs.shape[0])])
    return np.vstack([wall, sparse]) + rng.normal(0.0, sigma, (n + xs.shape[0], 3))


def test_a_flank_seen_edge_on_with_too_few_points_to_measure_is_not_grasped():
    """The D415 case ``cup_large-screw_resist-1-10``: a cup's outer column held 3 points on its sides.

    Two on one side and one on the other, fewer than a side needs to be measured, so the cell took
    the box faces (65 mm apart where the cup's chord is under 40 mm), nothing leaned (the row's
    secants from the crest to the last measured column read 0.3), and the fingers, closing 27 mm
    off the axis, pushed the cup out of the jaws. The oracle is the circle: the points' tangents
    ``x / sqrt(r^2 - x^2)`` lean past the pads' friction (0.5) at every one of them, so the cell
    is a flank the pads cannot hold; the columns seen face-on keep their measured contacts.
    """
    rng = np.random.default_rng(12)
    r, mu = 0.0325, 0.5
    half = np.array([r, r, 0.034])
    grid = face_grid(2 * half, 0.0106)
    i = len(grid.xs) - 2  # the outer column, about 21-32 mm off the axis
    j = (len(grid.zs) - 1) // 2
    sparse_x = [0.0226, 0.0262, 0.0246]
    assert all(x / np.sqrt(r**2 - x**2) > mu for x in sparse_x)  # the oracle: too steep for the pads
    local = _cup_row(rng, r, sparse_x, [1.0, 1.0, -1.0])
    face = FaceCloud(local, project(local, grid), grid.xs, grid.zs, half, 0.0007)
    cells = np.array([[k, j] for k in range(len(grid.xs) - 1)])
    contacts, slopes = contacts_and_slopes(face, cells)
    assert slopes[i].min() > mu
    assert contacts.flank.tolist() == [k == i for k in range(len(grid.xs) - 1)]
    inner = np.abs(0.5 * (grid.xs[:-1] + grid.xs[1:])) < 0.02
    assert contacts.measured[inner].all() and not contacts.flank[inner].any()


@pytest.mark.parametrize("points", [0, 1, 2])
def test_a_boxs_sparse_cell_at_its_faces_is_no_flank(points):
    """A box seen sparsely: a cell with fewer than three points a side, on the faces, or none.

    The oracle: the faces are flat at ``y = +-w/2``; points on them are where the fingers close, so
    the cell keeps the box faces and is graspable (no flank, nothing leaning) as before.
    """
    rng = np.random.default_rng(13)
    half = np.array([0.05, 0.03, 0.05])
    grid = face_grid(2 * half, 0.01)
    i, j = 2, 4
    x0, z0 = 0.5 * (grid.xs[i] + grid.xs[i + 1]), 0.5 * (grid.zs[j] + grid.zs[j + 1])
    far = np.column_stack([rng.uniform(-0.05, 0.05, 4000), np.full(4000, -0.03), rng.uniform(-0.05, 0.05, 4000)])
    far = far[(np.abs(far[:, 0] - x0) > 0.006) | (np.abs(far[:, 2] - z0) > 0.006)]  # this cell: sparse
    few = np.column_stack([np.full(points, x0), np.resize([0.03, -0.03], points), np.full(points, z0)])
    local = np.vstack([far, few]) + rng.normal(0.0, 0.0005, (far.shape[0] + points, 3))
    face = FaceCloud(local, project(local, grid), grid.xs, grid.zs, half, 0.0005)
    contacts, slopes = contacts_and_slopes(face, np.array([[i, j]]))
    assert not contacts.flank.any()
    np.testing.assert_allclose(np.abs(contacts.contacts[0, :, 1]), 0.03)
    assert slopes.max() < 0.15
