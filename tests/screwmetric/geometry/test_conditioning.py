"""Cloud conditioning against clouds whose truth is known (screwmetric.geometry.conditioning)."""

import numpy as np
import pytest

from screwmetric.errors import NoObjectFoundError
from screwmetric.geometry.conditioning import condition_cloud
from screwmetric.geometry.outliers import density_outliers, detached_pieces, neighbourhood_density
from screwmetric.geometry.segmentation import find_support_plane
from screwmetric.geometry.synthetic import sensor_scene

UP = np.array([0.0, 0.0, 1.0])


def test_the_density_test_drops_strays_and_keeps_the_surface():
    scene = sensor_scene(n=20000, noise=0.001, outliers=0.02, seed=1)
    out = density_outliers(neighbourhood_density(scene.points))
    strays = np.setdiff1d(np.arange(len(scene.points)), scene.object_points)
    assert len(strays) == 400
    local = (scene.points[strays] - scene.truth.center) @ scene.truth.rotation
    off = np.max(np.abs(local) - scene.truth.extents / 2, axis=1)  # how far outside the box
    assert out[strays[off > 0.01]].mean() > 0.98  # a centimetre off: always a stray
    assert out[strays].mean() > 0.7  # the few millimetres off a face are left to the edge fit
    assert out[scene.object_points].mean() < 0.002


def test_a_sparse_cloud_is_tested_at_its_own_scale():
    # 1,200 points on a 9 x 4 x 17 cm box: 5 mm voxels would see no surface at all
    scene = sensor_scene(extents=(0.09, 0.04, 0.17), n=1200, noise=0.001, seed=2)
    density = neighbourhood_density(scene.points)
    assert density.voxel > 0.005
    assert density_outliers(density).mean() < 0.01
    assert density.spacing == pytest.approx(np.sqrt(0.061 / 1200), rel=0.5)  # sqrt(area / points)


def test_a_tight_clump_apart_from_the_object_is_a_detached_piece():
    scene = sensor_scene(n=20000, noise=0.001, seed=3)
    rng = np.random.default_rng(0)
    beside = scene.truth.rotation @ np.array([0.0, 0.055, 0.0])  # 2 cm off the narrow face
    clump = scene.truth.center + beside + rng.normal(0.0, 0.002, (40, 3))
    cloud = np.vstack([scene.points, clump])
    density = neighbourhood_density(cloud)
    keep = ~density_outliers(density)
    assert keep[-40:].all()  # dense enough for the density test ...
    detached = detached_pieces(density, keep)
    assert detached[-40:].all()  # ... but apart from the object
    assert not detached[:-40].any()


def test_the_support_plane_is_found_and_the_boxes_top_is_not_taken_for_it():
    scene = sensor_scene(n=20000, noise=0.001, table=0.3, seed=4)
    plane = find_support_plane(scene.points, UP)
    assert plane is not None
    assert np.degrees(np.arccos(plane.normal @ UP)) < 0.5
    assert plane.offset == pytest.approx(0.0, abs=1e-3)  # the table top is at z = 0
    # The box alone: its top face is horizontal, but the box stands below it, not on it.
    alone = sensor_scene(n=20000, noise=0.001, seed=4)
    assert find_support_plane(alone.points, UP) is None


def test_a_tilted_plane_is_support_up_to_ten_degrees():
    scene = sensor_scene(n=8000, noise=0.001, table=0.3, seed=5)
    for tilt, found in ((5.0, True), (20.0, False)):
        t = np.radians(tilt)
        rot = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(t), -np.sin(t)], [0.0, np.sin(t), np.cos(t)]])
        plane = find_support_plane(scene.points @ rot.T, UP)
        assert (plane is not None and abs(np.degrees(np.arccos(plane.normal @ UP)) - tilt) < 0.5) == found


def test_segment_auto_keeps_the_hinted_object_and_counts_every_point():
    scene = sensor_scene(n=20000, noise=0.001, outliers=0.02, table=0.3, neighbour=0.1, seed=6)
    for hint, centre in ((scene.truth.center, scene.truth.center), (scene.neighbour_center, scene.neighbour_center)):
        result = condition_cloud(scene.points, UP, segment="auto", object_hint=hint)
        r = result.report
        assert r.kept + r.outliers + r.support + r.other == len(scene.points)
        assert r.clusters == 2 and r.support_plane is not None
        kept_centre = 0.5 * (result.points.min(axis=0) + result.points.max(axis=0))
        assert np.linalg.norm(kept_centre[:2] - centre[:2]) < 0.01
    largest = condition_cloud(scene.points, UP, segment="auto")  # no hint: the larger box
    assert np.linalg.norm(np.median(largest.points, axis=0)[:2] - scene.truth.center[:2]) < 0.02


def test_a_scene_with_no_object_is_refused():
    rng = np.random.default_rng(7)
    table = np.column_stack([rng.uniform(-0.15, 0.15, (5000, 2)), rng.normal(0.0, 0.001, 5000)])
    specks = rng.uniform([-0.1, -0.1, 0.05], [0.1, 0.1, 0.2], (20, 3))
    with pytest.raises(NoObjectFoundError) as info:
        condition_cloud(np.vstack([table, specks]), UP, segment="auto")
    assert info.value.code == "no_object_found" and info.value.field == "points"


def test_the_same_scene_gives_the_same_answer():
    scene = sensor_scene(n=10000, noise=0.001, table=0.3, neighbour=0.1, seed=8)
    a = condition_cloud(scene.points, UP, segment="auto")
    b = condition_cloud(scene.points, UP, segment="auto")
    pa, pb = a.report.support_plane, b.report.support_plane
    assert pa is not None and pb is not None
    np.testing.assert_array_equal(pa.normal, pb.normal)  # to the bit, although RANSAC draws at random
    assert pa.offset == pb.offset and pa.points == pb.points
    np.testing.assert_array_equal(a.indices, b.indices)


def test_none_keeps_every_point():
    scene = sensor_scene(n=5000, noise=0.001, outliers=0.05, seed=9)
    result = condition_cloud(scene.points, UP, cloud_filter="none")
    assert result.report.kept == len(scene.points) and result.report.outliers == 0


def test_table_points_off_the_objects_footprint_go_and_its_bleed_ring_stays():
    scene = sensor_scene(extents=(0.06, 0.06, 0.12), n=6000, noise=0.001, seed=10)
    rng = np.random.default_rng(1)
    c, rot = scene.truth.center, scene.truth.rotation
    ring = np.column_stack([rng.uniform(-0.03, 0.03, 200), np.full(200, 0.032), np.full(200, -0.06)])
    far = np.column_stack([rng.uniform(0.05, 0.09, 300), rng.uniform(-0.01, 0.01, 300), np.full(300, -0.06)])
    ring, far = c + ring @ rot.T, c + far @ rot.T  # 2 mm beside a face; 2-6 cm beyond one
    cloud = np.vstack([scene.points, ring, far])  # mask bleed beside the box, flying pixels on the table
    result = condition_cloud(cloud, UP)
    kept = set(result.indices.tolist())
    n = len(scene.points)
    assert sum(i in kept for i in range(n, n + 200)) > 190  # the ring is under the footprint's edge
    assert not any(i in kept for i in range(n + 200, n + 500))  # the far table points are not


def test_a_thin_objects_tail_of_strays_does_not_widen_its_box():
    from screwmetric.geometry.obb import fit_box

    rng = np.random.default_rng(11)
    r, h = 0.0095, 0.12  # a marker pen
    theta = rng.uniform(-2.4, 2.4, 1000)
    pen = np.column_stack([r * np.cos(theta), r * np.sin(theta), rng.uniform(0, h, 1000)])
    tail = np.column_stack([rng.uniform(0.01, 0.045, 120), rng.normal(0, 0.002, 120), rng.uniform(0.006, 0.02, 120)])
    cloud = np.vstack([pen, tail]) + rng.normal(0, 0.0007, (1120, 3))  # 11 % of the points: the fan
    conditioned = condition_cloud(cloud, UP)
    box = fit_box(conditioned.points, "gravity", UP, "edge_fit", conditioned.spacing).box
    assert np.all(box.extents[:2] < 2 * r + 0.004), box.extents  # the pen, not the pen and its fan
