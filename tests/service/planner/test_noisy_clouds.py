"""Plans on what a depth camera sends, against the true box (issue #10's cases).

The oracle is the box the cloud was sampled from (screwmetric.geometry.synthetic.sensor_scene) or,
for the real clouds, the true size of the boxes (shared/data/real_clouds/README.md).
"""

import numpy as np
import pytest

from screwmetric.errors import ObjectTooWideError
from screwmetric.geometry.cloud_io import load_cloud
from screwmetric.geometry.pivot import pivot_task
from screwmetric.geometry.se3 import invert, transform_points
from screwmetric.geometry.synthetic import box_scene, sensor_scene
from service.planner.gripper import hand_boxes, points_in_hand
from service.planner.pipeline import plan
from service.planner.types import PlanOptions

BOX = (0.16, 0.07, 0.21)


def options(scene, **kw):
    return PlanOptions(env_contacts=scene.truth.env, **kw)


def test_a_box_with_1mm_noise_plans_with_its_true_narrow_side(scorer):
    scene = sensor_scene(BOX, n=20000, noise=0.001, seed=0)
    result = plan(scene.points, scene.truth.screw, options(scene), scorer=scorer)
    assert result.bounding_box.extents[1] == pytest.approx(0.070, abs=1.5e-3)
    assert result.cloud.estimator == "edge_fit" and result.cloud.noise == pytest.approx(0.001, rel=0.3)
    assert len(result.poses) >= 5
    # What a user got before: min/max of 20,000 noisy points is ~8 mm too wide for the 8 cm hand.
    with pytest.raises(ObjectTooWideError):
        plan(scene.points, scene.truth.screw, options(scene, cloud_filter="none"), scorer=scorer)


@pytest.mark.parametrize(("sigma", "bound"), [(0.0005, 1e-3), (0.001, 1e-3), (0.002, 2e-3)])
def test_every_extent_sees_through_the_noise(scorer, sigma, bound):
    for seed in range(2):
        scene = sensor_scene(BOX, n=20000, noise=sigma, seed=seed)
        result = plan(scene.points, scene.truth.screw, options(scene), scorer=scorer)
        err = result.bounding_box.extents - scene.truth.extents
        assert np.all(np.abs(err[:2]) < bound), err  # the footprint
        # The bottom is the lowest points but for a few (the support hides it): their noise tail
        assert -bound < err[2] < 1.5 * sigma + bound, err


def test_two_percent_strays_within_3cm(scorer):
    scene = sensor_scene(BOX, n=20000, noise=0.001, outliers=0.02, seed=3)
    result = plan(scene.points, scene.truth.screw, options(scene), scorer=scorer)
    assert np.all(np.abs(result.bounding_box.extents - scene.truth.extents) < 1e-3)
    assert np.linalg.norm(result.bounding_box.center - scene.truth.center) < 1e-3
    assert result.cloud.outliers > 250  # most of the 400 strays; the rest lie within a few mm


def test_the_estimate_does_not_grow_with_the_point_count(scorer):
    extents = []
    for n in (2000, 200000):
        scene = sensor_scene(BOX, n=n, noise=0.001, seed=4)
        extents.append(plan(scene.points, scene.truth.screw, options(scene), scorer=scorer).bounding_box.extents)
    assert np.all(np.abs(extents[1] - extents[0]) < 1e-3)
    assert np.all(np.abs(extents[1] - np.array(BOX)) < 1e-3)


def test_a_scene_crop_plans_the_hinted_box_and_keeps_the_hand_off_its_neighbour(scorer):
    scene = sensor_scene(BOX, n=20000, noise=0.001, outliers=0.02, table=0.3, neighbour=0.1, seed=5)
    hint = tuple(float(v) for v in scene.truth.center)
    result = plan(
        scene.points, scene.truth.screw, options(scene, segment="auto", object_hint=hint, max_poses=50), scorer=scorer
    )
    assert np.linalg.norm(result.bounding_box.center - scene.truth.center) < 0.01
    assert np.all(np.abs(result.bounding_box.extents - scene.truth.extents) < 2e-3)
    report = result.cloud
    assert report.clusters == 2 and report.support > 10000 and report.support_plane is not None
    assert report.received == len(scene.points)  # every point counted once
    near = scene.points[np.linalg.norm(scene.points - scene.neighbour_center, axis=1) < 0.1]  # the other box
    for pose in result.poses:
        local = transform_points(invert(pose.matrix), near)
        assert not points_in_hand(local, hand_boxes(result.gripper, pose.width)).any()
    # Without segmentation the crop is one 30 cm object, as before
    with pytest.raises(ObjectTooWideError):
        plan(scene.points, scene.truth.screw, options(scene), scorer=scorer)


@pytest.mark.parametrize("sigma", [0.001, 0.002])
def test_the_fingers_open_past_the_measured_layer(scorer, sigma):
    scene = sensor_scene((0.16, 0.06, 0.21), n=20000, noise=sigma, seed=6)
    result = plan(scene.points, scene.truth.screw, options(scene, max_poses=30), scorer=scorer)
    assert len(result.poses) >= 10
    kept = scene.points[np.isfinite(result.point_scores)]
    # The true faces are 30 mm from the centre: the fingers clear them by the hand's clearance,
    # less a cell's measurement error (a sigma: the median of a dozen noisy points)
    assert all(p.width / 2 >= 0.030 + result.gripper.clearance - sigma for p in result.poses)
    for pose in result.poses:
        assert pose.width <= result.gripper.max_opening + 1e-12
        local = transform_points(invert(pose.matrix), kept)
        # no point inside the hand but the noise tail within three sigmas of a face
        assert not points_in_hand(local, hand_boxes(result.gripper, pose.width), margin=-3 * sigma).any()
        # the contacts are on the measured faces: 70 mm apart to within the noise
        assert np.linalg.norm(pose.contacts[1] - pose.contacts[0]) == pytest.approx(0.06, abs=3 * sigma)


def test_a_noiseless_cloud_gives_the_min_max_box(scorer):
    scene = box_scene(extents=(0.16, 0.06, 0.21), n=8000)
    robust = plan(scene.points, scene.screw, PlanOptions(env_contacts=scene.env), scorer=scorer).bounding_box
    plain = plan(scene.points, scene.screw, PlanOptions(env_contacts=scene.env, cloud_filter="none"), scorer=scorer)
    # within the fit's resolution on a cloud this sparse (0.4 mm steps per face)
    np.testing.assert_allclose(robust.extents, plain.bounding_box.extents, atol=1e-3)


REAL = {"cheezit_cracker_box": (0.060, 0.158, 0.210), "domino_sugar_box": (0.038, 0.089, 0.175)}


@pytest.mark.parametrize("name", sorted(REAL))
def test_real_clouds_robust_box_is_nearer_the_true_box(real_clouds_dir, scorer, name):
    points = load_cloud(real_clouds_dir / f"{name}.ply").points
    task = pivot_task(points)
    true = np.array(REAL[name])
    fits = {}
    for mode in ("robust", "none"):
        box = plan(
            points, task.screw, PlanOptions(env_contacts=task.env, cloud_filter=mode), scorer=scorer
        ).bounding_box
        fits[mode] = box.extents[[1, 0, 2]]  # narrow, long, height
    closer = np.abs(fits["robust"] - true) < np.abs(fits["none"] - true)
    if name == "domino_sugar_box":
        assert closer.all(), fits
    else:
        # CheezIt: narrow and long side nearer; its top face's points lie 8 mm below its highest
        # ones (views registered a few mm apart), so the fitted top is there (docs/geometry.md).
        assert closer[:2].all(), fits
        assert abs(fits["robust"][2] - true[2]) < 0.016
