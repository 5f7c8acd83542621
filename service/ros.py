"""ROS 2 messages without a ROS install: ``sensor_msgs/PointCloud2`` in, ``PoseStamped`` and ``moveit_msgs/Grasp`` out.

The ``rosbags`` library (pure Python, no ROS) does the CDR serialisation and reads rosbag2 files
(SQLite3 or MCAP storage) and ROS 1 bags: it is the well-kept reader of these formats, so none of
CDR's alignment rules or MCAP's chunking is ours. What is ours is reading a PointCloud2's bytes as
points, as the message definition says (``sensor_msgs/msg/PointCloud2``, ``PointField``):

* the cloud is ``height`` rows of ``width`` points; a point is ``point_step`` bytes, a row
  ``row_step`` bytes (rows may be padded); ``is_bigendian`` gives the byte order;
* ``x``, ``y`` and ``z`` are ``PointField`` s (FLOAT32 or FLOAT64, one element each) at their
  ``offset`` in a point; every other field (rgb, intensity, ring, padding) is skipped;
* with ``is_dense`` false, points with a NaN or infinite coordinate are the message's invalid
  points (an organised depth image's missing pixels) and are skipped, as every ROS consumer does;
  a message that says it is dense keeps them, and the service's cloud validation refuses it.

Points keep the message's order (row by row), so a PointCloud2 plans exactly as the same float32
points sent as ``application/octet-stream`` (a test). The cloud's ``header.frame_id`` is the
request frame and its ``header.stamp`` the stamp of the poses answered in ROS form
(:func:`ros_answer`). Types are those of ROS 2 Humble (PointCloud2 and the pose messages are
the same in every ROS 2 release).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from screwmetric.errors import CloudFormatError, InvalidInputError, InvalidPointsError
from service.schemas import PlanParams

POINTCLOUD2 = "sensor_msgs/msg/PointCloud2"
#: Media type of a plan body that is one CDR-serialised PointCloud2 (``rclpy.serialization.serialize_message``).
POINTCLOUD2_MEDIA_TYPE = "application/x-ros2-pointcloud2"
#: PointField datatypes of coordinates: FLOAT32 and FLOAT64.
_COORDINATE_TYPES = {7: "f4", 8: "f8"}


@lru_cache(maxsize=1)
def typestore() -> Any:
    """The ROS 2 Humble message types (rosbags' typestore, built once)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


@dataclass(frozen=True)
class RosCloud:
    """The points of a PointCloud2 and where they were seen.

    Attributes:
        points: Shape (N, 3), metres, float64, in the message's order.
        frame_id: ``header.frame_id`` (may be empty).
        stamp_ns: ``header.stamp`` in nanoseconds.
        invalid: Points skipped as invalid (a non-finite coordinate, ``is_dense`` false).
    """

    points: NDArray[np.float64]
    frame_id: str
    stamp_ns: int
    invalid: int


def cloud_from_pointcloud2(msg: Any) -> RosCloud:
    """The xyz points of a deserialised PointCloud2 (see the module docstring for the rules).

    Raises:
        InvalidPointsError: no FLOAT32/FLOAT64 ``x``, ``y``, ``z`` fields, fields past the point's
            end, or fewer bytes than ``height`` rows of ``row_step``.
    """
    fields = {f.name: f for f in msg.fields}
    order = ">" if msg.is_bigendian else "<"
    formats, offsets = [], []
    for axis in "xyz":
        field = fields.get(axis)
        if field is None or field.datatype not in _COORDINATE_TYPES or field.count not in (0, 1):
            raise InvalidPointsError(
                f"the PointCloud2 needs a FLOAT32 or FLOAT64 field {axis!r} of one element; its fields are "
                f"{[(f.name, f.datatype, f.count) for f in msg.fields]}",
                field="points",
            )
        formats.append(order + _COORDINATE_TYPES[field.datatype])
        offsets.append(int(field.offset))
    width, height, point_step, row_step = int(msg.width), int(msg.height), int(msg.point_step), int(msg.row_step)
    ends = [o + np.dtype(f).itemsize for o, f in zip(offsets, formats, strict=True)]
    if max(ends) > point_step or width * point_step > row_step:
        raise InvalidPointsError(
            f"the PointCloud2's fields end at byte {max(ends)} of a {point_step}-byte point, or its {width} points "
            f"do not fit a {row_step}-byte row",
            field="points",
        )
    data = np.asarray(msg.data, dtype=np.uint8)
    if data.size < height * row_step:
        raise InvalidPointsError(
            f"the PointCloud2 has {data.size} bytes of data, fewer than its {height} rows of {row_step} bytes",
            field="points",
        )
    rows = data[: height * row_step].reshape(height, row_step)[:, : width * point_step]
    point = np.dtype({"names": ["x", "y", "z"], "formats": formats, "offsets": offsets, "itemsize": point_step})
    packed = np.ascontiguousarray(rows).view(point).reshape(-1)
    points = np.empty((packed.shape[0], 3), dtype=np.float64)
    for k, axis in enumerate("xyz"):
        points[:, k] = packed[axis]
    invalid = 0
    if not msg.is_dense:
        finite = np.isfinite(points).all(axis=1)
        invalid = int(finite.size - np.count_nonzero(finite))
        if invalid:
            points = points[finite]
    stamp = msg.header.stamp
    return RosCloud(points, str(msg.header.frame_id), int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec), invalid)


def cloud_from_cdr(data: bytes) -> RosCloud:
    """The points of one CDR-serialised PointCloud2 (a plan body of :data:`POINTCLOUD2_MEDIA_TYPE`).

    Raises:
        InvalidPointsError: the bytes are not a PointCloud2, or it holds no xyz points.
    """
    try:
        msg = typestore().deserialize_cdr(data, POINTCLOUD2)
    except Exception as exc:  # rosbags raises struct, index and its own errors on bad bytes
        raise InvalidPointsError(
            f"the body is not a CDR-serialised sensor_msgs/msg/PointCloud2 ({type(exc).__name__}: {exc})",
            field="points",
        ) from exc
    return cloud_from_pointcloud2(msg)


def with_cloud_header(params: PlanParams, cloud: RosCloud) -> PlanParams:
    """``params`` with the cloud's header: its ``frame_id`` (when set) and ``stamp_ns`` (unless given).

    Raises:
        InvalidInputError: ``params`` names another frame than the cloud's (the service does not
            transform clouds).
    """
    header: dict[str, str | int] = {} if "stamp_ns" in params.model_fields_set else {"stamp_ns": cloud.stamp_ns}
    if cloud.frame_id:
        if "frame_id" in params.model_fields_set and params.frame_id != cloud.frame_id:
            raise InvalidInputError(
                f"frame_id {params.frame_id!r} is not the PointCloud2's frame {cloud.frame_id!r}; "
                "leave frame_id out, or transform the cloud first",
                field="frame_id",
            )
        header["frame_id"] = cloud.frame_id
    return params.model_copy(update=header)


def pointcloud2(
    points: NDArray[np.floating[Any]], frame_id: str, stamp_ns: int = 0, *, extra_bytes: int = 0, height: int = 1
) -> Any:
    """A PointCloud2 of float32 ``x y z`` (then ``extra_bytes`` of padding a point), ``height`` rows.

    What a depth camera's driver publishes, for tests and tools; ``points`` (N, 3) must split into
    ``height`` rows, NaN rows being the invalid pixels (``is_dense`` is then false).
    """
    types = typestore().types
    pts = np.ascontiguousarray(points, dtype="<f4")
    if pts.shape[0] % height:
        raise InvalidInputError(f"{pts.shape[0]} points do not split into {height} rows", field="height")
    step = 12 + extra_bytes
    raw = np.zeros((pts.shape[0], step), dtype=np.uint8)
    raw[:, :12] = pts.view(np.uint8).reshape(-1, 12)
    fields = [types["sensor_msgs/msg/PointField"](name, 4 * k, 7, 1) for k, name in enumerate("xyz")]
    stamp = types["builtin_interfaces/msg/Time"](stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)
    header = types["std_msgs/msg/Header"](stamp, frame_id)
    width = pts.shape[0] // height
    dense = bool(np.isfinite(pts).all())
    return types[POINTCLOUD2](header, height, width, fields, False, step, step * width, raw.reshape(-1), dense)


def pointcloud2_cdr(msg: Any) -> bytes:
    """A PointCloud2 serialised as CDR (little endian), the bytes a ROS 2 subscription hands out."""
    return bytes(typestore().serialize_cdr(msg, POINTCLOUD2))


#: File suffixes of bags (a rosbag2 directory, with its ``metadata.yaml``, is one too).
BAG_SUFFIXES = (".mcap", ".db3", ".bag")


def is_bag(path: str | Path) -> bool:
    """Whether ``path`` is a bag: a rosbag2 directory or a ``.mcap``, ``.db3`` or ROS 1 ``.bag`` file."""
    bag = Path(path)
    return (bag.is_dir() and (bag / "metadata.yaml").is_file()) or bag.suffix.lower() in BAG_SUFFIXES


def read_bag_cloud(path: str | Path, topic: str, index: int = 0) -> RosCloud:
    """The ``index``-th PointCloud2 on ``topic`` of a rosbag2 (SQLite3 or MCAP) or ROS 1 bag.

    Raises:
        CloudFormatError: the bag cannot be read, has no such topic, its topic is not a
            PointCloud2, or it has fewer than ``index + 1`` messages there.
    """
    from rosbags.highlevel import AnyReader

    bag = Path(path)
    try:
        with AnyReader([bag], default_typestore=typestore()) as reader:
            connections = [c for c in reader.connections if c.topic == topic]
            if not connections:
                topics = sorted({f"{c.topic} ({c.msgtype})" for c in reader.connections})
                raise CloudFormatError(f"{bag.name} has no topic {topic!r}; it has {topics}", field="topic")
            kinds = {c.msgtype for c in connections}
            if kinds != {POINTCLOUD2}:
                raise CloudFormatError(f"{topic} carries {sorted(kinds)}, not {POINTCLOUD2}", field="topic")
            for seen, (connection, _, raw) in enumerate(reader.messages(connections=connections)):
                if seen == index:
                    return cloud_from_pointcloud2(reader.deserialize(raw, connection.msgtype))
    except CloudFormatError:
        raise
    except Exception as exc:  # rosbags' reader errors: not a bag, a torn file
        raise CloudFormatError(f"{bag.name}: not a readable bag ({type(exc).__name__}: {exc})", field="path") from exc
    raise CloudFormatError(f"{topic} has fewer than {index + 1} messages in {bag.name}", field="message")


def _stamped(frame_id: str, stamp_ns: int) -> dict[str, Any]:
    return {
        "stamp": {"sec": stamp_ns // 1_000_000_000, "nanosec": stamp_ns % 1_000_000_000},
        "frame_id": frame_id,
    }


def _pose(position: list[float], quaternion_xyzw: list[float]) -> dict[str, Any]:
    x, y, z = position
    qx, qy, qz, qw = quaternion_xyzw
    return {"position": {"x": x, "y": y, "z": z}, "orientation": {"x": qx, "y": qy, "z": qz, "w": qw}}


def _translation(stamp: dict[str, Any], vector: dict[str, float], distance: float) -> dict[str, Any]:
    """A ``moveit_msgs/GripperTranslation``: ``distance`` along ``vector`` (at least half of it)."""
    return {
        "direction": {"header": stamp, "vector": vector},
        "desired_distance": distance,
        "min_distance": 0.5 * distance,
    }


def _posture(width: float, stamp: dict[str, Any]) -> dict[str, Any]:
    """A ``trajectory_msgs/JointTrajectory`` setting the two finger joints to half ``width`` each."""
    return {
        "header": stamp,
        "joint_names": ["panda_finger_joint1", "panda_finger_joint2"],
        "points": [
            {
                "positions": [width / 2, width / 2],
                "velocities": [],
                "accelerations": [],
                "effort": [],
                "time_from_start": {"sec": 0, "nanosec": 500_000_000},
            }
        ],
    }


def ros_answer(body: dict[str, Any], stamp_ns: int = 0) -> dict[str, Any]:
    """A plan body's poses as ROS messages in JSON form (the answer's ``ros`` with ``format=ros``).

    * ``poses``: ``geometry_msgs/PoseStamped`` of each TCP pose, in the body's ``frame_id``,
      stamped ``stamp_ns`` (the cloud's stamp; 0 when the cloud had none, which tf2 reads as
      "the latest transform");
    * ``grasps``: ``moveit_msgs/Grasp`` of each: ``grasp_pose`` the same PoseStamped,
      ``grasp_quality`` the pose's score, ``pre_grasp_approach`` along the TCP's approach axis
      (``z``, in the request frame) over the distance from the pre-grasp pose, the same back out
      as ``post_grasp_retreat``, the fingers open to the gripper's opening before and closed to the
      grasp's width after (the Panda's finger joints, half the width each); ``max_contact_force``
      is left 0 (MoveIt's "no limit"), ``allowed_touch_objects`` empty.
    """
    frame = str(body["frame_id"])
    stamp = _stamped(frame, stamp_ns)
    opening = float(body["gripper"].get("max_opening", 0.08))
    poses, grasps = [], []
    for pose in body["poses"]:
        stamped = {"header": stamp, "pose": _pose(pose["position"], pose["quaternion_xyzw"])}
        offset = np.subtract(pose["position"], pose["pregrasp_position"])
        distance = float(np.linalg.norm(offset))
        approach = {"x": pose["approach"][0], "y": pose["approach"][1], "z": pose["approach"][2]}
        retreat = {k: -v for k, v in approach.items()}
        poses.append(stamped)
        grasps.append(
            {
                "id": f"screwgrasp_{pose['rank']}",
                "pre_grasp_posture": _posture(opening, stamp),
                "grasp_posture": _posture(float(pose["width"]), stamp),
                "grasp_pose": stamped,
                "grasp_quality": float(pose["score"]),
                "pre_grasp_approach": _translation(stamp, approach, distance),
                "post_grasp_retreat": _translation(stamp, retreat, distance),
                "post_place_retreat": _translation(stamp, retreat, distance),
                "max_contact_force": 0.0,
                "allowed_touch_objects": [],
            }
        )
    return {"poses": poses, "grasps": grasps}
