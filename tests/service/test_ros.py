"""ROS 2 I/O: PointCloud2 bytes read as the message definition says, bags, and the ROS-shaped answer."""

from __future__ import annotations

import numpy as np
import pytest

from screwmetric.errors import CloudFormatError, InvalidPointsError
from service.ros import (
    cloud_from_cdr,
    cloud_from_pointcloud2,
    is_bag,
    pointcloud2,
    pointcloud2_cdr,
    read_bag_cloud,
    ros_answer,
    typestore,
)

TYPES = typestore().types
FLOAT32, FLOAT64, UINT8 = 7, 8, 2


def _message(points, *, big_endian=False, coord="f4", height=2, pad_row=8, nan_rows=(), dense=False):
    """A PointCloud2 built field by field with numpy (the oracle): x y z, then rgb and a ring byte, rows padded."""
    order = ">" if big_endian else "<"
    size = np.dtype(coord).itemsize
    point = np.dtype(
        {
            "names": ["x", "y", "z", "rgb", "ring"],
            "formats": [order + coord] * 3 + [order + "f4", "u1"],
            "offsets": [0, size, 2 * size, 3 * size + 4, 3 * size + 8],  # a gap before rgb
            "itemsize": 3 * size + 12,
        }
    )
    pts = np.array(points, dtype=np.float64)
    pts[list(nan_rows)] = np.nan
    width = pts.shape[0] // height
    packed = np.zeros(pts.shape[0], dtype=point)
    for k, axis in enumerate("xyz"):
        packed[axis] = pts[:, k]
    packed["rgb"], packed["ring"] = 0.5, 7
    row_step = width * point.itemsize + pad_row
    data = np.zeros((height, row_step), dtype=np.uint8)
    data[:, : width * point.itemsize] = packed.view(np.uint8).reshape(height, -1)
    kind = FLOAT32 if coord == "f4" else FLOAT64
    fields = [TYPES["sensor_msgs/msg/PointField"](n, point.fields[n][1], kind, 1) for n in "xyz"]
    fields += [
        TYPES["sensor_msgs/msg/PointField"]("rgb", point.fields["rgb"][1], FLOAT32, 1),
        TYPES["sensor_msgs/msg/PointField"]("ring", point.fields["ring"][1], UINT8, 1),
    ]
    stamp = TYPES["builtin_interfaces/msg/Time"](1734267000, 250_000_000)
    header = TYPES["std_msgs/msg/Header"](stamp, "camera_depth_optical_frame")
    return TYPES["sensor_msgs/msg/PointCloud2"](
        header, height, width, fields, big_endian, point.itemsize, row_step, data.reshape(-1), dense
    )


@pytest.mark.parametrize(("big_endian", "coord"), [(False, "f4"), (True, "f4"), (False, "f8"), (True, "f8")])
def test_points_are_read_at_their_offsets_in_padded_rows(rng, big_endian, coord):
    points = rng.uniform(-1, 1, size=(12, 3))
    cloud = cloud_from_pointcloud2(_message(points, big_endian=big_endian, coord=coord))
    expected = points.astype(np.float32).astype(np.float64) if coord == "f4" else points
    np.testing.assert_array_equal(cloud.points, expected)  # the same points, in the message's order
    assert cloud.frame_id == "camera_depth_optical_frame"
    assert cloud.stamp_ns == 1734267000 * 10**9 + 250_000_000
    assert cloud.invalid == 0


def test_invalid_points_of_a_sparse_cloud_are_skipped_and_a_dense_one_keeps_them(rng):
    points = rng.uniform(-1, 1, size=(12, 3))
    sparse = cloud_from_pointcloud2(_message(points, nan_rows=(2, 7)))
    np.testing.assert_array_equal(sparse.points, np.delete(points.astype(np.float32), [2, 7], axis=0))
    assert sparse.invalid == 2
    dense = cloud_from_pointcloud2(_message(points, nan_rows=(2,), dense=True))
    assert dense.points.shape == (12, 3) and np.isnan(dense.points[2]).all()  # validation refuses it later


def test_cdr_round_trip_through_rosbags(rng):
    points = rng.uniform(-1, 1, size=(40, 3))
    data = pointcloud2_cdr(pointcloud2(points, "base_link", 5_000_000_123, extra_bytes=4, height=4))
    cloud = cloud_from_cdr(data)
    np.testing.assert_array_equal(cloud.points, points.astype(np.float32))
    assert (cloud.frame_id, cloud.stamp_ns) == ("base_link", 5_000_000_123)


def test_malformed_clouds_are_refused_naming_the_points():
    msg = _message(np.zeros((4, 3)))
    no_z = TYPES["sensor_msgs/msg/PointCloud2"](
        msg.header, msg.height, msg.width, msg.fields[:2], False, msg.point_step, msg.row_step, msg.data, True
    )
    with pytest.raises(InvalidPointsError, match="field 'z'") as info:
        cloud_from_pointcloud2(no_z)
    assert info.value.field == "points"
    short = TYPES["sensor_msgs/msg/PointCloud2"](
        msg.header, msg.height, msg.width, msg.fields, False, msg.point_step, msg.row_step, msg.data[:-9], True
    )
    with pytest.raises(InvalidPointsError, match="fewer than its 2 rows"):
        cloud_from_pointcloud2(short)
    with pytest.raises(InvalidPointsError, match="not a CDR-serialised"):
        cloud_from_cdr(b"\x00\x01\x00\x00garbage")


def test_a_bag_gives_its_nth_cloud_and_names_what_it_has(tmp_path, rng):
    from rosbags.rosbag2 import StoragePlugin, Writer

    bag = tmp_path / "capture"
    clouds = [rng.uniform(-1, 1, size=(30, 3)) for _ in range(3)]
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/camera/points", "sensor_msgs/msg/PointCloud2", typestore=typestore())
        for i, pts in enumerate(clouds):
            writer.write(conn, 1000 + i, pointcloud2_cdr(pointcloud2(pts, "camera", 1000 + i)))
    assert is_bag(bag) and not is_bag(tmp_path / "cloud.ply")
    second = read_bag_cloud(bag, "/camera/points", 1)
    np.testing.assert_array_equal(second.points, clouds[1].astype(np.float32))
    assert second.stamp_ns == 1001
    with pytest.raises(CloudFormatError, match=r"no topic '/depth'.*camera/points") as info:
        read_bag_cloud(bag, "/depth")
    assert info.value.field == "topic"
    with pytest.raises(CloudFormatError, match="fewer than 4 messages"):
        read_bag_cloud(bag, "/camera/points", 3)


def test_the_ros_answer_carries_each_pose_its_approach_and_the_fingers():
    body = {
        "frame_id": "base_link",
        "gripper": {"name": "franka_panda_hand", "max_opening": 0.08},
        "poses": [
            {
                "rank": 0,
                "score": 0.93,
                "position": [0.5, 0.1, 0.2],
                "quaternion_xyzw": [0.0, 1.0, 0.0, 0.0],  # z of the TCP pointing down
                "pregrasp_position": [0.5, 0.1, 0.3],
                "approach": [0.0, 0.0, -1.0],
                "width": 0.06,
            }
        ],
    }
    ros = ros_answer(body, stamp_ns=3_500_000_000)
    stamped = ros["poses"][0]
    assert stamped["header"] == {"stamp": {"sec": 3, "nanosec": 500_000_000}, "frame_id": "base_link"}
    assert stamped["pose"]["position"] == {"x": 0.5, "y": 0.1, "z": 0.2}
    assert stamped["pose"]["orientation"] == {"x": 0.0, "y": 1.0, "z": 0.0, "w": 0.0}
    grasp = ros["grasps"][0]
    assert grasp["grasp_pose"] == stamped and grasp["grasp_quality"] == 0.93
    approach = grasp["pre_grasp_approach"]
    assert approach["direction"]["vector"] == {"x": 0.0, "y": 0.0, "z": -1.0}  # down, in base_link
    assert approach["desired_distance"] == pytest.approx(0.1)  # the pre-grasp pose is 10 cm back
    assert grasp["post_grasp_retreat"]["direction"]["vector"] == {"x": -0.0, "y": -0.0, "z": 1.0}
    assert grasp["pre_grasp_posture"]["points"][0]["positions"] == [0.04, 0.04]  # open: 8 cm
    assert grasp["grasp_posture"]["points"][0]["positions"] == [0.03, 0.03]  # at the 6 cm grasp width
