"""Synthetic scenes: the sampled points lie where the box (and the table, and the neighbour) are."""

import numpy as np
import pytest

from screwmetric.geometry.obb import OrientedBox
from screwmetric.geometry.pivot import pivot_edge
from screwmetric.geometry.synthetic import box_scene, sensor_scene, yaw


def in_box_frame(points, center, rotation):
    return (points - center) @ rotation


def test_box_scene_samples_every_face_but_the_bottom():
    scene = box_scene(extents=(0.16, 0.06, 0.21), angle=0.6, origin=(0.5, 0.1, 0.0), n=2000, seed=1)
    np.testing.assert_allclose(scene.rotation, yaw(0.6))
    np.testing.assert_allclose(scene.center, [0.5, 0.1, 0.105])
    local = in_box_frame(scene.points, scene.center, scene.rotation)
    half = np.array([0.08, 0.03, 0.105])
    on_face = np.isclose(np.abs(local), half, atol=1e-12)
    assert np.all(on_face.any(axis=1)) and np.all(np.abs(local) <= half + 1e-12)
    assert not np.any(np.isclose(local[:, 2], -half[2], atol=1e-12) & ~on_face[:, :2].any(axis=1)), "no bottom"
    assert scene.points[:, 2].min() >= -1e-12  # nothing below the table
    truth = pivot_edge(OrientedBox(scene.center, scene.rotation, scene.extents), 0)
    np.testing.assert_array_equal(scene.edge_mid, truth.edge_mid)
    assert scene.env == truth.env


def box_gap(local, extents):
    """Distance of box-frame points to the box's surface (0 on it), metres."""
    q = np.abs(local) - np.asarray(extents) / 2
    return np.abs(np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0))


def test_sensor_scene_spreads_its_noise_as_asked():
    noise = 0.001
    scene = sensor_scene(n=5000, noise=noise, seed=0)
    truth = scene.truth
    assert len(scene.points) == len(scene.object_points) == 5000
    local = in_box_frame(scene.points, truth.center, truth.rotation)
    gap = np.min(np.abs(np.abs(local) - truth.extents / 2), axis=1)  # distance to the nearest face plane
    assert np.sqrt(np.mean(gap**2)) == pytest.approx(noise, rel=0.05)  # |N(0, noise)| along the normal
    np.testing.assert_array_equal(np.sort(truth.points, axis=0), np.sort(scene.points, axis=0))


def test_sensor_scene_adds_strays_table_and_neighbour_where_asked():
    noise, n = 0.0005, 5000
    strays = sensor_scene(n=n, noise=noise, outliers=0.05, outlier_range=0.03, seed=1)
    truth = strays.truth
    rest = np.delete(strays.points, strays.object_points, axis=0)
    assert len(rest) == 250
    assert np.all(box_gap(in_box_frame(rest, truth.center, truth.rotation), truth.extents) < 0.03 * np.sqrt(3) + 0.005)
    table = sensor_scene(n=n, noise=noise, table=0.3, seed=1)
    flat = np.delete(table.points, table.object_points, axis=0)
    assert np.all(np.abs(flat[:, 2]) < 5 * noise)
    assert np.all(np.abs(flat[:, :2] - table.truth.center[:2]) <= 0.15 + 5 * noise)
    inside = np.all(np.abs(in_box_frame(flat, table.truth.center, table.truth.rotation)[:, :2]) < [0.07, 0.025], axis=1)
    assert not inside.any(), "the box stands on the table: no table points under it"
    pair = sensor_scene(n=n, noise=noise, neighbour=0.1, seed=1)
    assert pair.neighbour_center is not None
    offset = in_box_frame(pair.neighbour_center, pair.truth.center, pair.truth.rotation)
    np.testing.assert_allclose(offset, [0.08 + 0.1 + 0.03, 0.0, (0.12 - 0.21) / 2], atol=1e-12)
    other = in_box_frame(np.delete(pair.points, pair.object_points, axis=0), pair.neighbour_center, pair.truth.rotation)
    assert np.all(box_gap(other, [0.06, 0.06, 0.12]) < 5 * noise)
