"""The hand camera: matrix conventions, metric depth, segmentation, and clouds on the surface."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from screwmetric.geometry.se3 import invert, transform_points
from sim_harness.camera import CameraConfig, Intrinsics, camera_pose_from_view, deproject, look_at, render, view_matrix
from sim_harness.capture import T_HAND_CAMERA, camera_pose, capture_object_cloud, look_at_viewpoints, voxel_decimate
from sim_harness.errors import NoObjectError
from sim_harness.objects import get_object
from sim_harness.robot import PandaRobot
from sim_harness.scene import Scene
from sim_harness.sensor import D415, IDEAL

#: Exact depth and segmentation: these tests check the geometry of the renderer and the mount.
EXACT = CameraConfig(sensor=IDEAL)


def box_surface_distance(points: np.ndarray, T_base_box: np.ndarray, size: tuple[float, ...]) -> np.ndarray:
    """Unsigned distance of base-frame points to the surface of a box (full extents ``size``)."""
    q = np.abs(transform_points(invert(T_base_box), points)) - 0.5 * np.asarray(size)
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    inside = np.minimum(q.max(axis=1), 0.0)
    return np.asarray(np.abs(outside + inside))


def seen_faces(points: np.ndarray, T_base_box: np.ndarray, size: tuple[float, ...]) -> set[int]:
    """Faces of a box (0..5: -x, +x, -y, +y, -z, +z) that hold at least 500 of the points."""
    local = transform_points(invert(T_base_box), points) / (0.5 * np.asarray(size))
    axis = np.abs(local).argmax(axis=1)
    face = 2 * axis + (local[np.arange(len(local)), axis] > 0)
    ids, counts = np.unique(face, return_counts=True)
    return {int(i) for i, c in zip(ids, counts, strict=True) if c >= 500}


def test_intrinsics_match_the_projection_matrix() -> None:
    config = CameraConfig()
    k = config.intrinsics()
    assert (k.width, k.height) == (640, 480)
    assert k.fy == pytest.approx(240.0 / np.tan(np.radians(42.5 / 2)))
    assert k.fx == k.fy and (k.cx, k.cy) == (319.5, 239.5)
    T = look_at([0.3, 0.2, 0.5], [0.55, 0.0, 0.05])
    rng = np.random.default_rng(3)
    world_pts = np.array([0.55, 0.0, 0.05]) + rng.uniform(-0.1, 0.1, (20, 3))
    # OpenGL pipeline: clip = P V X, window = (ndc + 1) / 2 * size, rows counted from the top.
    view = np.asarray(view_matrix(T)).reshape(4, 4).T
    proj = np.asarray(config.projection_matrix()).reshape(4, 4).T
    clip = (proj @ view @ np.c_[world_pts, np.ones(20)].T).T
    ndc = clip[:, :3] / clip[:, 3:]
    u_gl = (ndc[:, 0] + 1) / 2 * k.width - 0.5
    v_gl = (1 - ndc[:, 1]) / 2 * k.height - 0.5
    uv = k.project(transform_points(invert(T), world_pts))
    assert np.allclose(uv[:, 0], u_gl, atol=1e-6) and np.allclose(uv[:, 1], v_gl, atol=1e-6)


def test_view_matrix_inverts_and_matches_pybullet_look_at() -> None:
    T = look_at([0.3, -0.2, 0.45], [0.55, 0.05, 0.05])
    assert np.allclose(camera_pose_from_view(view_matrix(T)), T, atol=1e-9)
    # OpenGL's up is the optical frame's -y.
    ref = p.computeViewMatrix([0.3, -0.2, 0.45], [0.55, 0.05, 0.05], (-T[:3, 1]).tolist())
    assert np.allclose(view_matrix(T), ref, atol=1e-6)
    # The optical axis points at the target.
    direction = np.array([0.25, 0.25, -0.4])
    assert np.allclose(T[:3, 2], direction / np.linalg.norm(direction))


def test_look_at_viewpoints_surround_the_object() -> None:
    centre = np.array([0.55, 0.0, 0.1])
    poses = look_at_viewpoints(centre, 3, distance=0.4)
    assert len(poses) == 3
    for T in poses:
        assert np.linalg.norm(T[:3, 3] - centre) == pytest.approx(0.4)
        assert np.allclose(T[:3, 3] + 0.4 * T[:3, 2], centre)
        assert T[2, 3] > centre[2] + 0.2
    assert poses[0][0, 3] < centre[0] and abs(poses[0][1, 3]) < 1e-9
    assert poses[1][1, 3] * poses[2][1, 3] < 0


def test_deproject_plane_skips_holes_and_voxel_decimation_keeps_measured_points() -> None:
    k = Intrinsics(500.0, 500.0, 31.5, 23.5, 64, 48)
    depth = np.full((48, 64), 0.8, dtype=np.float32)
    mask = np.zeros((48, 64), dtype=bool)
    mask[10:20, 30:40] = True
    T = np.eye(4)
    T[:3, 3] = [0.1, 0.2, 0.3]
    pts = deproject(depth, mask, k, T)
    assert pts.shape == (100, 3)
    assert np.allclose(pts[:, 2], 1.1)
    assert np.allclose(pts[0], [0.1 + (30 - 31.5) * 0.8 / 500, 0.2 + (10 - 23.5) * 0.8 / 500, 1.1])
    holed = depth.copy()
    holed[10, 30:35] = 0.0  # five holes: no points there
    holed[11, 30] = np.nan
    assert deproject(holed, mask, k, T).shape == (94, 3)
    # One measured point per voxel, the first of each, in input order; nothing averaged.
    points = np.array([[0.011, 0.0, 0.0], [0.001, 0.001, 0.001], [0.003, 0.003, 0.003], [0.012, 0.0, 0.0]])
    down = voxel_decimate(points, 0.01)
    assert np.array_equal(down, points[:2])
    assert voxel_decimate(np.zeros((0, 3)), 0.01).shape == (0, 3)


def test_box_cloud_lies_on_the_box_surface(world: tuple[Scene, PandaRobot]) -> None:
    scene, robot = world
    spec = get_object("cracker_box")
    robot.reset_home()
    body = scene.spawn(spec, (0.55, 0.05), 0.4)
    cloud = capture_object_cloud(scene, robot, n_views=3, config=EXACT)
    assert len(cloud.views) == 3 and cloud.object_id == body
    for view in cloud.views:
        assert view.rgb.shape == (480, 640, 3) and view.rgb.dtype == np.uint8
        assert view.depth.shape == (480, 640) and view.depth.dtype == np.float32
        assert view.segmentation.dtype == np.int32
        assert view.mask(body).sum() > 2000, f"segmentation empty with renderer {scene.renderer}"
        assert scene.robot_id not in np.unique(view.segmentation[view.mask(body)])
    assert sum(cloud.points_per_view) == len(cloud.points)
    distance = box_surface_distance(cloud.points, scene.object_pose(), spec.size)
    assert np.median(distance) <= 0.002
    assert np.percentile(distance, 95) <= 0.005
    # The merged views see more faces of the box than any one of them.
    single = [deproject(v.depth, v.mask(body), v.intrinsics, v.T_base_camera) for v in cloud.views]
    per_view = [seen_faces(points, scene.object_pose(), spec.size) for points in single]
    merged = seen_faces(cloud.points, scene.object_pose(), spec.size)
    assert len(merged) > max(len(f) for f in per_view) and merged >= set().union(*per_view)
    # The camera poses are the hand mount at the reached configurations.
    assert np.allclose(cloud.views[-1].T_base_camera[:3, 3], cloud.camera_poses[-1][:3, 3])
    thinned = capture_object_cloud(scene, robot, n_views=1, voxel=0.005, config=EXACT, teleport=True)
    assert 0 < len(thinned.points) < thinned.points_per_view[0]
    # Every kept point is one of the measured ones.
    view = thinned.views[0]
    measured = deproject(view.depth, view.mask(body), view.intrinsics, view.T_base_camera)
    assert {tuple(q) for q in thinned.points} <= {tuple(q) for q in measured}


def test_hand_camera_follows_the_hand_and_the_sensor_is_chosen(world: tuple[Scene, PandaRobot]) -> None:
    scene, robot = world
    robot.reset_home()
    scene.spawn(get_object("sugar_box"), (0.45, 0.0))
    T = camera_pose(robot)
    assert np.allclose(T, robot.hand_pose() @ T_HAND_CAMERA)
    assert T[2, 2] < -0.99, "at home the camera looks straight down"
    clean = render(scene, T, EXACT)
    again = render(scene, T, EXACT)
    noisy = render(scene, T, CameraConfig(sensor=D415), np.random.default_rng(0))
    assert np.array_equal(clean.depth, again.depth)
    assert CameraConfig().sensor == D415, "the camera is a D415 unless told otherwise"
    body = scene.require_object()
    mask = clean.mask(body)
    assert mask.sum() > 1000
    # The box top is 0.175 m high; the camera is about 0.53 m above the table.
    top = float(np.median(clean.depth[mask]))
    assert top == pytest.approx(T[2, 3] - 0.175, abs=0.003)
    # Away from the mask's border the D415's error is its disparity noise, sigma = z^2 s / (f B).
    inner = mask & np.roll(mask, 5, 0) & np.roll(mask, -5, 0) & np.roll(mask, 5, 1) & np.roll(mask, -5, 1)
    inner &= noisy.depth > 0
    error = (noisy.depth - clean.depth)[inner]
    sigma = top**2 * D415.subpixel_rms / D415.focal_baseline
    assert 0.8 * sigma < float(np.std(error)) < 1.2 * sigma
    # Seen from outside, the robot's pixels carry its body id and the link indices decoded.
    outside = render(scene, look_at([0.9, 0.5, 0.7], [0.3, 0.0, 0.35]), EXACT)
    robot_pixels = outside.segmentation == scene.robot_id
    links = set(np.unique(outside.link_index[robot_pixels]).tolist())
    assert robot.hand_link in links and len(links) >= 5 and links <= set(range(-1, 12))
    assert set(np.unique(outside.segmentation).tolist()) <= {-1, scene.plane_id, scene.table_id, scene.robot_id, body}
    scene.remove_object()
    with pytest.raises(NoObjectError):
        capture_object_cloud(scene, robot, n_views=1)
