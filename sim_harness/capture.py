"""The hand camera at work: its mount on the Panda, the viewpoints, and the object's merged cloud.

Mount: the camera sits on the hand's +x side, :data:`T_HAND_CAMERA` = 0.06 m along the hand's
``x`` and 0.045 m along its ``z`` from the ``panda_hand`` origin, its optical axes parallel to
the hand's (optical ``z`` = hand ``z`` = approach direction, optical ``x`` = hand ``x``, optical
``y`` = hand ``y``, the closing direction). From there the fingers stay outside the image.

:func:`capture_object_cloud` looks at the object from up to three viewpoints
(:func:`look_at_viewpoints`), renders each through the camera's depth sensor
(:func:`sim_harness.camera.render`), deprojects the pixels segmented as the object and merges
them. For a bounded size the merged cloud is decimated to one *measured* point per voxel
(:func:`voxel_decimate`), never averaged and never cleaned: the service gets the noise, the
flying pixels and the table bleed as the camera made them, and removing them is its job
(DESIGN.md section 11). A centroid filter would average the depth noise away (a 3 mm voxel on a
face seen from 0.4 m holds about 20 pixels of each view that sees it, so the noise would shrink
about 4.5 times) and pull flying pixels towards the surface: the cloud would look far better
than the sensor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.se3 import invert, validate_transform
from sim_harness.camera import CameraConfig, CameraImage, deproject, look_at, render
from sim_harness.errors import EmptyCloudError, UnreachablePoseError
from sim_harness.panda import HOME_Q, T_HAND_TCP
from sim_harness.robot import PandaRobot
from sim_harness.scene import Scene

Matrix = NDArray[np.float64]
Points = NDArray[np.float64]

#: ``T_hand,camera``: the optical frame 6 cm along the hand's x and 4.5 cm along its z, shape (4, 4).
T_HAND_CAMERA: Matrix = np.array(
    [[1.0, 0.0, 0.0, 0.06], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.045], [0.0, 0.0, 0.0, 1.0]]
)


@dataclass(frozen=True)
class PartialCloud:
    """The object's points as the camera saw them, merged over the views.

    Attributes:
        points: Shape (N, 3), metres, base frame.
        views: The rendered views, in capture order.
        object_id: Body id whose pixels were kept.
        points_per_view: Points each view contributed (before the voxel decimation).
        voxel: Voxel edge of the decimation (one measured point kept per voxel), metres, or ``None``.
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


def camera_pose(robot: PandaRobot) -> Matrix:
    """``T_base,camera`` of the hand-mounted camera at the robot's current configuration, (4, 4)."""
    return robot.hand_pose() @ T_HAND_CAMERA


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


def voxel_decimate(points: ArrayLike, voxel: float) -> Points:
    """Keep one measured point per cubic voxel: the first one (in input order) falling in it.

    Unlike a centroid filter this averages nothing, so each kept point is a point the camera
    measured, with its noise; flying pixels and table bleed survive where they fall in a voxel of
    their own. The cloud stays bounded (at most one point per ``voxel``-sized cube).

    Args:
        points: Shape (N, 3), metres.
        voxel: Voxel edge, metres (> 0).

    Returns:
        Shape (M, 3), M <= N: a subset of the rows of ``points``, in their input order.
    """
    if not voxel > 0.0:
        raise InvalidInputError(f"voxel must be a positive length, got {voxel}", field="voxel")
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(pts) == 0:
        return pts.copy()
    keys = np.floor(pts / voxel).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    return np.asarray(pts[np.sort(first)], dtype=np.float64)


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
    rng: np.random.Generator | None = None,
) -> PartialCloud:
    """Look at the spawned object from ``n_views`` viewpoints and merge its masked depth points.

    Args:
        scene: The scene with an object spawned.
        robot: Its robot (the arm is moved to each viewpoint).
        n_views: 1 to 3 views (see :func:`look_at_viewpoints`).
        voxel: If given, decimate the merged cloud to one measured point per voxel of this edge,
            metres (:func:`voxel_decimate`).
        config: Camera settings and the depth sensor model.
        distance: Camera-to-object distance, metres.
        elevation: Line-of-sight angle below the horizontal, degrees.
        teleport: Set the joints directly instead of simulating the motions.
        return_home: Go back to the home configuration afterwards.
        seed: Seed of the sensor's generator (when ``rng`` is not given).
        rng: Generator of the sensor's random draws, used in place of ``seed``.

    Returns:
        The object's points in the base frame and the views.

    Raises:
        NoObjectError: nothing is spawned.
        EmptyCloudError: no view saw the object.
        UnreachablePoseError: no viewpoint could be reached (one that cannot is skipped, as a
            robot would; ``views`` and ``points_per_view`` then hold the others).
    """
    body = scene.require_object()
    lo, hi = scene.object_aabb()
    centre = 0.5 * (lo + hi)
    generator = rng if rng is not None else np.random.default_rng(seed)
    views: list[CameraImage] = []
    chunks: list[Points] = []
    unreachable: UnreachablePoseError | None = None
    for wanted in look_at_viewpoints(centre, n_views, distance=distance, elevation=elevation):
        try:
            reached = move_camera_to(robot, wanted, teleport=teleport)
        except UnreachablePoseError as exc:  # a robot skips the view it cannot reach
            unreachable = exc
            continue
        image = render(scene, reached, config, generator)
        views.append(image)
        chunks.append(deproject(image.depth, image.mask(body), image.intrinsics, image.T_base_camera))
    if return_home:
        if teleport:
            robot.set_joint_positions(np.asarray(HOME_Q))
        else:
            robot.move_joints(np.asarray(HOME_Q))
    if not chunks and unreachable is not None:
        raise unreachable
    points = np.concatenate(chunks, axis=0)
    if len(points) == 0:
        raise EmptyCloudError(
            "no view saw the object; check that it is on the table within reach and that the "
            "renderer draws segmentation (scene.renderer)"
        )
    if voxel is not None:
        points = voxel_decimate(points, voxel)
    return PartialCloud(points, tuple(views), body, tuple(len(c) for c in chunks), voxel)
