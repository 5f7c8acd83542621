"""ROS-shaped I/O over HTTP: a PointCloud2 body plans as its points do, and format=ros answers ROS messages."""

import httpx
import numpy as np
import pytest

from screwmetric.geometry.synthetic import sensor_scene
from service.ros import POINTCLOUD2_MEDIA_TYPE, pointcloud2, pointcloud2_cdr

SCENE = sensor_scene(extents=(0.16, 0.06, 0.21), n=6000, noise=0.001, outliers=0.02, seed=3)
TRUTH = SCENE.truth


def _query(**extra):
    items = [("screw_l", ",".join(map(str, TRUTH.screw.l))), ("screw_m", ",".join(map(str, TRUTH.screw.m)))]
    items += [("env_contact", ",".join(map(str, [*e.point, *e.normal]))) for e in TRUTH.env]
    return items + [(k, str(v)) for k, v in extra.items()]


def _pose_arrays(body):
    return [(p["matrix"], p["width"], p["score"], p["contacts"]) for p in body["poses"]]


def test_a_pointcloud2_plans_exactly_as_the_same_float32_points(client: httpx.Client):
    """An organised cloud (2 rows) with invalid pixels, noise and strays, as a depth driver sends it."""
    points = SCENE.points.astype("<f4")
    with_holes = np.insert(points, [10, 500, 3001], np.nan, axis=0)  # three missing pixels
    with_holes = np.vstack([with_holes, np.full((1, 3), np.nan, dtype="<f4")])  # 6004 points: two rows
    cdr = pointcloud2_cdr(pointcloud2(with_holes, "camera_depth_optical_frame", 7_000_000_042, extra_bytes=4, height=2))
    ros = client.post(
        "/v1/plan", content=cdr, params=_query(format="ros"), headers={"content-type": POINTCLOUD2_MEDIA_TYPE}
    )
    raw = client.post(
        "/v1/plan",
        content=points.tobytes(),
        params=_query(frame_id="camera_depth_optical_frame"),
        headers={"content-type": "application/octet-stream"},
    )
    assert ros.status_code == 200, ros.text
    assert raw.status_code == 200, raw.text
    a, b = ros.json(), raw.json()
    assert a["poses"] and _pose_arrays(a) == _pose_arrays(b)  # the same plan, bit for bit
    assert a["region"] == b["region"] and a["bounding_box"] == b["bounding_box"]
    assert a["cloud"]["received"] == points.shape[0]  # the invalid pixels were never points
    assert a["frame_id"] == "camera_depth_optical_frame"  # from the message's header
    stamped = a["ros"]["poses"][0]
    assert stamped["header"] == {"stamp": {"sec": 7, "nanosec": 42}, "frame_id": "camera_depth_optical_frame"}
    position = stamped["pose"]["position"]
    assert [position[k] for k in "xyz"] == a["poses"][0]["position"]
    assert len(a["ros"]["grasps"]) == len(a["poses"]) and b["ros"] is None


def test_a_query_frame_other_than_the_clouds_is_refused(client: httpx.Client):
    cdr = pointcloud2_cdr(pointcloud2(SCENE.points, "camera_link"))
    answer = client.post(
        "/v1/plan", content=cdr, params=_query(frame_id="base_link"), headers={"content-type": POINTCLOUD2_MEDIA_TYPE}
    )
    assert answer.status_code == 422
    assert answer.json()["error"]["field"] == "frame_id"


@pytest.mark.parametrize("body", [b"", b"\x00\x01\x00\x00not a cloud"])
def test_bytes_that_are_not_a_pointcloud2_are_422(client: httpx.Client, body):
    answer = client.post("/v1/plan", content=body, params=_query(), headers={"content-type": POINTCLOUD2_MEDIA_TYPE})
    assert answer.status_code == 422
    assert answer.json()["error"] | {"message": ""} == {"code": "invalid_points", "field": "points", "message": ""}


def test_the_clients_send_a_pointcloud2_as_it_is(base_url):
    """GraspClient.plan_pointcloud2 (and the async one) against the same points through plan()."""
    import asyncio

    from screwgrasp_client import AsyncGraspClient, GraspClient, GraspServiceError

    cdr = pointcloud2_cdr(pointcloud2(SCENE.points, "camera_link", 1_500_000_000))
    options = {
        "screw_l": TRUTH.screw.l,
        "screw_m": TRUTH.screw.m,
        "env_contacts": [(e.point, e.normal) for e in TRUTH.env],
    }
    with GraspClient(base_url) as client:
        from_message = client.plan_pointcloud2(cdr, format="ros", **options)
        from_points = client.plan(SCENE.points.astype("<f4"), frame_id="camera_link", **options)
        with pytest.raises(GraspServiceError) as info:
            client.plan_pointcloud2(SCENE.points, **options)  # an array is not a serialised message
        assert info.value.field == "points"

    async def run_async():
        async with AsyncGraspClient(base_url) as client:
            return await client.plan_pointcloud2(cdr, **options)

    from_async = asyncio.run(run_async())
    assert from_message.frame_id == "camera_link" and from_message.poses
    for other in (from_points, from_async):
        assert [p.matrix.tolist() for p in other.poses] == [p.matrix.tolist() for p in from_message.poses]
    assert from_message.ros is not None and from_message.ros["poses"][0]["header"]["stamp"] == {
        "sec": 1,
        "nanosec": 500_000_000,
    }
