"""Geometry of clouds, boxes, rigid transforms and screws (numpy arrays in, named tuples out)."""

from screwmetric.geometry.cloud import PointCloud, check_spans_volume, validate_points
from screwmetric.geometry.cloud_io import load_cloud, save_cloud
from screwmetric.geometry.obb import (
    OrientedBox,
    bounding_box,
    gravity_aligned_box,
    minimal_box,
    object_frame,
    pca_box,
)
from screwmetric.geometry.screw import Screw, screw_from_axis_point, screw_from_plucker, transform_screw
from screwmetric.geometry.se3 import (
    Pose,
    compose,
    invert,
    matrix_from_pose,
    pose_from_matrix,
    quaternion_from_rotation,
    rotation_from_quaternion,
    transform_points,
)

__all__ = [
    "OrientedBox",
    "PointCloud",
    "Pose",
    "Screw",
    "bounding_box",
    "check_spans_volume",
    "compose",
    "gravity_aligned_box",
    "invert",
    "load_cloud",
    "matrix_from_pose",
    "minimal_box",
    "object_frame",
    "pca_box",
    "pose_from_matrix",
    "quaternion_from_rotation",
    "rotation_from_quaternion",
    "save_cloud",
    "screw_from_axis_point",
    "screw_from_plucker",
    "transform_points",
    "transform_screw",
    "validate_points",
]
