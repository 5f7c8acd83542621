"""An eye-in-hand RGB-D camera like an Intel RealSense D415, mounted on the Panda hand.

Camera frame (``T_base,camera``): the optical frame of OpenCV, ``z`` forward along the line of
sight, ``x`` to the right of the image, ``y`` down the image; pixel ``(u, v)`` = (column, row),
row 0 at the top, integer coordinates at pixel centres. With intrinsics ``fx, fy, cx, cy`` a point
``(X, Y, Z)`` in that frame lands on ``u = fx X / Z + cx``, ``v = fy Y / Z + cy``.

PyBullet's view matrix is OpenGL's (camera looking along its own ``-z``, ``y`` up), so
``view = inv(T_base,camera @ diag(1, -1, -1, 1))``, passed column-major. The projection is
``p.computeProjectionMatrixFOV`` with the vertical field of view, which gives square pixels
``fx = fy = (H / 2) / tan(fov_v / 2)`` and ``cx = W / 2 - 0.5``, ``cy = H / 2 - 0.5``.

Mount: the camera sits on the hand's +x side, :data:`T_HAND_CAMERA` = 0.06 m along the hand's
``x`` and 0.045 m along its ``z`` from the ``panda_hand`` origin, its optical axes parallel to
the hand's (optical ``z`` = hand ``z`` = approach direction, optical ``x`` = hand ``x``, optical
``y`` = hand ``y``, the closing direction). From there the fingers stay outside the image.

Depth: PyBullet returns the OpenGL depth buffer ``d`` in [0, 1]; the metric depth along the
optical axis is ``z = far * near / (far - (far - near) * d)``. Optional noise (off by default)
adds a Gaussian error with standard deviation ``depth_noise * z^2`` (metres, ``depth_noise`` in
1/m) like a stereo camera whose error grows with the square of the distance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pybullet as p
from numpy.typing import ArrayLike, NDArray

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.se3 import invert, transform_points, validate_transform
from sim_harness.errors import EmptyCloudError, UnreachablePoseError
from sim_harness.robot import HOME_Q, T_HAND_TCP, PandaRobot
from sim_harness.scene import Scene, native_output_silenced

Matrix = NDArray[np.float64]
Points = NDArray[np.float64]

#: ``T_hand,camera``: the optical frame 6 cm along the hand's x and 4.5 cm along its z, shape (4, 4).
T_HAND_CAMERA: Matrix = np.array(
    [[1.0, 0.0, 0.0, 0.06], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.045], [0.0, 0.0, 0.0, 1.0]]
)
#: OpenCV optical frame to OpenGL camera frame (y and z flipped), shape (4, 4).
CV_TO_GL: Matrix = np.diag([1.0, -1.0, -1.0, 1.0])
#: Bits PyBullet uses for the link index in a segmentation value (objectUniqueId in the low 24).
_LINK_SHIFT = 24


@dataclass(frozen=True)
class CameraConfig:
    """Image size, field of view and clipping planes (D415 colour stream at 640 x 480).

    Attributes:
        width: Image width, pixels.
        height: Image height, pixels.
        fov_v: Vertical field of view, degrees.
        near: Near clipping plane, metres.
        far: Far clipping plane, metres.
        depth_noise: Depth noise coefficient, 1/m (std = depth_noise * z^2); 0 disables it.
    """

    width: int = 640
    height: int = 480
    fov_v: float = 42.5
    near: float = 0.05
    far: float = 3.0
    depth_noise: float = 0.0

    def intrinsics(self) -> Intrinsics:
        """The pinhole intrinsics that match the projection matrix."""
        fy = 0.5 * self.height / math.tan(math.radians(self.fov_v) / 2.0)
        return Intrinsics(fy, fy, self.width / 2.0 - 0.5, self.height / 2.0 - 0.5, self.width, self.height)

    def projection_matrix(self) -> list[float]:
        """PyBullet's (OpenGL, column-major) projection matrix, 16 floats."""
        return list(p.computeProjectionMatrixFOV(self.fov_v, self.width / self.height, self.near, self.far))


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels (see the module docstring for the pixel convention).

    Attributes:
        fx: Focal length along u, pixels.
        fy: Focal length along v, pixels.
        cx: Principal point column, pixels.
        cy: Principal point row, pixels.
        width: Image width, pixels.
        height: Image height, pixels.
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def matrix(self) -> Matrix:
        """The 3x3 camera matrix ``K``."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def project(self, points_camera: ArrayLike) -> Points:
        """Pixel coordinates ``(u, v)`` of points in the camera frame, shape (N, 3) -> (N, 2)."""
        pts = np.asarray(points_camera, dtype=np.float64).reshape(-1, 3)
        return np.stack([self.fx * pts[:, 0] / pts[:, 2] + self.cx, self.fy * pts[:, 1] / pts[:, 2] + self.cy], axis=1)


@dataclass(frozen=True)
class CameraImage:
    """One rendered view.

    Attributes:
        rgb: Colour, shape (H, W, 3), uint8.
        depth: Depth along the optical axis, metres, shape (H, W), float32 (``far`` where empty).
        segmentation: Body id seen at each pixel, shape (H, W), int32 (-1: nothing).
        link_index: Link index seen at each pixel, shape (H, W), int32 (-1: base link or nothing).
        intrinsics: The pinhole intrinsics.
        T_base_camera: Pose of the optical frame in the base frame, shape (4, 4).
    """

    rgb: NDArray[np.uint8]
    depth: NDArray[np.float32]
    segmentation: NDArray[np.int32]
    link_index: NDArray[np.int32]
    intrinsics: Intrinsics
    T_base_camera: Matrix

    def mask(self, body: int) -> NDArray[np.bool_]:
        """Pixels that show ``body``, shape (H, W)."""
        return np.asarray(self.segmentation == body)


@dataclass(frozen=True)
class PartialCloud:
    """The object's points as the camera saw them, merged over the views.

    Attributes:
        points: Shape (N, 3), metres, base frame.
        views: The rendered views, in capture order.
        object_id: Body id whose pixels were kept.
        points_per_view: Points each view contributed (before any voxel filter).
        voxel: Voxel edge used to thin the merged cloud, metres, or ``None``.
    """

    points: Points
    views: tuple[CameraImage, ...]
    object_id: int
    points_per_view: tuple[int, ...] = field(default=())
    voxel: float | None = None

    @property
    def camera_poses(self) -> tuple[Matrix, ...]:
        """``T_base,camera`` of each view."""
        return tuple(view.T_base_camera for view in self.views)


def view_matrix(T_base_camera: ArrayLike) -> list[float]:
    """PyBullet's view matrix (OpenGL, column-major, 16 floats) for an optical-frame pose (4, 4)."""
    t = validate_transform(T_base_camera, field="T_base_camera")
    world_to_gl = invert(t @ CV_TO_GL)
    return [float(v) for v in world_to_gl.T.reshape(-1)]


def camera_pose_from_view(view: ArrayLike) -> Matrix:
    """Invert :func:`view_matrix`: the optical-frame pose ``T_base,camera`` (4, 4) of a view matrix."""
    world_to_gl = np.asarray(view, dtype=np.float64).reshape(4, 4).T
    return invert(world_to_gl) @ CV_TO_GL


def camera_pose(robot: PandaRobot) -> Matrix:
    """``T_base,camera`` of the hand-mounted camera at the robot's current configuration, (4, 4)."""
    return robot.hand_pose() @ T_HAND_CAMERA


def render(
    scene: Scene,
    T_base_camera: ArrayLike,
    config: CameraConfig = CameraConfig(),
    rng: np.random.Generator | None = None,
) -> CameraImage:
    """Render colour, metric depth and segmentation from a camera pose.

    Args:
        scene: The scene (its renderer is used).
        T_base_camera: Optical-frame pose, shape (4, 4), base frame.
        config: Image size, field of view, clipping planes, depth noise.
        rng: Generator for the depth noise (default ``np.random.default_rng(0)``).
    """
    pose = validate_transform(T_base_camera, field="T_base_camera")
    w, h = config.width, config.height
    with native_output_silenced():  # the EGL plugin prints its vendor on the first frames
        _, _, rgba, depth_buffer, seg = p.getCameraImage(
            w,
            h,
            viewMatrix=view_matrix(pose),
            projectionMatrix=config.projection_matrix(),
            renderer=scene.renderer_flag,
            flags=p.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX,
            physicsClientId=scene.client,
        )
    rgb = np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)[:, :, :3].copy()
    d = np.asarray(depth_buffer, dtype=np.float64).reshape(h, w)
    near, far = config.near, config.far
    depth = far * near / (far - (far - near) * d)
    if config.depth_noise > 0.0:
        generator = rng if rng is not None else np.random.default_rng(0)
        depth = depth + generator.normal(0.0, 1.0, depth.shape) * config.depth_noise * depth**2
    raw = np.asarray(seg, dtype=np.int64).reshape(h, w)
    valid = raw >= 0
    body = np.where(valid, raw & ((1 << _LINK_SHIFT) - 1), -1).astype(np.int32)
    link = np.where(valid, (raw >> _LINK_SHIFT) - 1, -1).astype(np.int32)
    return CameraImage(rgb, depth.astype(np.float32), body, link, config.intrinsics(), pose)


def deproject(
    depth: NDArray[np.floating], mask: NDArray[np.bool_], intrinsics: Intrinsics, T_base_camera: ArrayLike
) -> Points:
    """Back-project the masked depth pixels to points in the base frame.

    Args:
        depth: Depth along the optical axis, metres, shape (H, W).
        mask: Pixels to keep, shape (H, W).
        intrinsics: The camera's intrinsics.
        T_base_camera: Optical-frame pose, shape (4, 4).

    Returns:
        Shape (N, 3), metres, base frame, in row-major pixel order.
    """
    if depth.shape != mask.shape:
        raise InvalidInputError(f"depth {depth.shape} and mask {mask.shape} must have the same shape", field="mask")
    rows, cols = np.nonzero(mask)
    z = depth[rows, cols].astype(np.float64)
    x = (cols - intrinsics.cx) * z / intrinsics.fx
    y = (rows - intrinsics.cy) * z / intrinsics.fy
    return transform_points(T_base_camera, np.stack([x, y, z], axis=1))


def voxel_downsample(points: ArrayLike, voxel: float) -> Points:
    """Replace the points in each cubic voxel by their centroid.

    Args:
        points: Shape (N, 3), metres.
        voxel: Voxel edge, metres (> 0).

    Returns:
        Shape (M, 3), M <= N, ordered by voxel index (deterministic).
    """
    if not voxel > 0.0:
        raise InvalidInputError(f"voxel must be a positive length, got {voxel}", field="voxel")
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(pts) == 0:
        return pts.copy()
    keys = np.floor(pts / voxel).astype(np.int64)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    sums = np.zeros((len(counts), 3))
    np.add.at(sums, inverse, pts)
    return np.asarray(sums / counts[:, None], dtype=np.float64)


def look_at(eye: ArrayLike, target: ArrayLike, up: ArrayLike = (0.0, 0.0, 1.0)) -> Matrix:
    """Optical-frame pose at ``eye`` looking at ``target`` (both (3,), base frame), shape (4, 4).

    The image's ``y`` (down) axis is ``z x up``, horizontal; ``x = y x z``. This roll suits the
    hand mount: the fingers' closing axis stays horizontal.
    """
    e = np.asarray(eye, dtype=np.float64)
    z = np.asarray(target, dtype=np.float64) - e
    norm = float(np.linalg.norm(z))
    if norm < 1e-9:
        raise InvalidInputError("eye and target must differ", field="eye")
    z /= norm
    y = np.cross(z, np.asarray(up, dtype=np.float64))
    if float(np.linalg.norm(y)) < 1e-6:
        y = np.cross(z, [1.0, 0.0, 0.0])
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    t = np.eye(4)
    t[:3, :3] = np.stack([x, y, z], axis=1)
    t[:3, 3] = e
    return t


def look_at_viewpoints(
    object_center: ArrayLike,
    n: int = 3,
    *,
    distance: float = 0.4,
    elevation: float = 55.0,
    spread: float = 50.0,
) -> list[Matrix]:
    """Camera poses around and above an object, looking at its centre.

    The first view is above the object on the robot's side ("above-front"); the second and third
    are turned by ``+spread`` and ``-spread`` degrees about the vertical through the object (left
    and right of the first).

    Args:
        object_center: Point to look at, shape (3,), base frame, metres.
        n: Number of views, 1 to 3.
        distance: Camera-to-centre distance, metres.
        elevation: Angle of the line of sight below the horizontal, degrees.
        spread: Azimuth offset of the side views, degrees.

    Returns:
        ``n`` optical-frame poses ``T_base,camera``, each shape (4, 4).
    """
    if not 1 <= n <= 3:
        raise InvalidInputError(f"n must be 1, 2 or 3 views, got {n}", field="n")
    c = np.asarray(object_center, dtype=np.float64)
    toward_base = math.atan2(-c[1], -c[0])
    offsets = [0.0, math.radians(spread), -math.radians(spread)][:n]
    el = math.radians(elevation)
    poses = []
    for off in offsets:
        az = toward_base + off
        eye = c + distance * np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
        poses.append(look_at(eye, c))
    return poses


def move_camera_to(robot: PandaRobot, T_base_camera: ArrayLike, *, teleport: bool = False) -> Matrix:
    """Move the arm so that the hand camera is at ``T_base_camera`` (or turned 180 deg about its axis).

    Args:
        robot: The robot carrying the camera.
        T_base_camera: Wanted optical-frame pose, shape (4, 4).
        teleport: Set the joints directly instead of moving through the simulation.

    Returns:
        The reached optical-frame pose, shape (4, 4).

    Raises:
        UnreachablePoseError: neither roll of the camera can be reached.
    """
    wanted = validate_transform(T_base_camera, field="T_base_camera")
    flip = np.diag([-1.0, -1.0, 1.0, 1.0])
    best = None
    for candidate in (wanted, wanted @ flip):
        tcp = candidate @ invert(T_HAND_CAMERA) @ T_HAND_TCP
        solution = robot.ik_solution(tcp)
        if solution.success:
            best = solution
            break
    if best is None:
        raise UnreachablePoseError(
            f"the camera pose at {np.round(wanted[:3, 3], 3).tolist()} is out of reach; use a smaller "
            "distance or a higher elevation in look_at_viewpoints",
            field="T_base_camera",
        )
    if teleport:
        robot.set_joint_positions(best.q)
    else:
        robot.move_joints(best.q)
    return camera_pose(robot)


def capture_object_cloud(
    scene: Scene,
    robot: PandaRobot,
    n_views: int = 3,
    voxel: float | None = None,
    *,
    config: CameraConfig = CameraConfig(),
    distance: float = 0.4,
    elevation: float = 55.0,
    teleport: bool = False,
    return_home: bool = True,
    seed: int = 0,
) -> PartialCloud:
    """Look at the spawned object from ``n_views`` viewpoints and merge its masked depth points.

    Args:
        scene: The scene with an object spawned.
        robot: Its robot (the arm is moved to each viewpoint).
        n_views: 1 to 3 views (see :func:`look_at_viewpoints`).
        voxel: If given, thin the merged cloud to one centroid per voxel of this edge, metres.
        config: Camera settings.
        distance: Camera-to-object distance, metres.
        elevation: Line-of-sight angle below the horizontal, degrees.
        teleport: Set the joints directly instead of simulating the motions.
        return_home: Go back to the home configuration afterwards.
        seed: Seed of the depth noise generator.

    Returns:
        The object's points in the base frame and the views.

    Raises:
        NoObjectError: nothing is spawned.
        EmptyCloudError: no view saw the object.
    """
    body = scene.require_object()
    lo, hi = scene.object_aabb()
    centre = 0.5 * (lo + hi)
    rng = np.random.default_rng(seed)
    views: list[CameraImage] = []
    chunks: list[Points] = []
    for wanted in look_at_viewpoints(centre, n_views, distance=distance, elevation=elevation):
        reached = move_camera_to(robot, wanted, teleport=teleport)
        image = render(scene, reached, config, rng)
        views.append(image)
        chunks.append(deproject(image.depth, image.mask(body), image.intrinsics, image.T_base_camera))
    if return_home:
        if teleport:
            robot.set_joint_positions(np.asarray(HOME_Q))
        else:
            robot.move_joints(np.asarray(HOME_Q))
    points = np.concatenate(chunks, axis=0)
    if len(points) == 0:
        raise EmptyCloudError(
            "no view saw the object; check that it is on the table within reach and that the "
            "renderer draws segmentation (scene.renderer)"
        )
    if voxel is not None:
        points = voxel_downsample(points, voxel)
    return PartialCloud(points, tuple(views), body, tuple(len(c) for c in chunks), voxel)


def remove_outliers(points: ArrayLike, radius: float = 0.01, min_neighbors: int = 3) -> Points:
    """Drop isolated points: those with fewer than ``min_neighbors`` others within ``radius`` metres.

    Segmentation edges leave a stray pixel now and then (a mask pixel whose depth is the table's);
    one such point far from the object is enough to inflate the bounding box the planner and the
    tasks are built on.

    Args:
        points: Shape (N, 3), metres.
        radius: Neighbourhood radius, metres.
        min_neighbors: Neighbours a point needs to stay.

    Returns:
        The kept points, shape (M, 3).
    """
    from scipy.spatial import cKDTree

    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(pts) == 0:
        return pts
    counts = cKDTree(pts).query_ball_point(pts, r=radius, return_length=True)
    return pts[np.asarray(counts) > min_neighbors]
