"""gRPC through a real channel to the server started beside uvicorn."""

import contextlib
import json
import time

import grpc
import numpy as np
import pytest
from grpc_health.v1 import health_pb2, health_pb2_grpc
from grpc_reflection.v1alpha import reflection_pb2, reflection_pb2_grpc

from screwmetric.geometry.pivot import pivot_task
from screwmetric.geometry.synthetic import box_scene
from service.grpc.gen.screwgrasp.v1 import planner_pb2 as pb
from service.grpc.gen.screwgrasp.v1 import planner_pb2_grpc as pb_grpc
from service.grpc.server import ERROR_METADATA_KEY
from service.settings import ServiceSettings
from tests.conftest import running_server


def request_for(points, task, **extra):
    return pb.PlanRequest(
        points=np.asarray(points, "<f4").tobytes(),
        screw=pb.Screw(axis=task.screw.l.tolist(), point=task.edge_mid.tolist()),
        env_contacts=[pb.EnvContact(point=e.point, normal=e.normal) for e in task.env],
        **extra,
    )


@pytest.fixture()
def stub(server):
    with grpc.insecure_channel(server.grpc) as channel:
        yield pb_grpc.GraspPlannerStub(channel)


def error_of(exc: grpc.RpcError) -> dict:
    return json.loads(dict(exc.trailing_metadata())[ERROR_METADATA_KEY])["error"]


def test_grpc_metric(stub):
    reply = stub.Metric(pb.MetricRequest(c1=[0, -0.03, 0], n1=[0, 1, 0], c2=[0, 0.03, 0], n2=[0, -1, 0], l=[1, 0, 0]))
    assert reply.status == "optimal" and reply.eta == pytest.approx(0.39285, abs=1e-6)
    infeasible = stub.Metric(
        pb.MetricRequest(c1=[0.06, -0.03, 0], n1=[0, 1, 0], c2=[0.06, 0.03, 0], n2=[0, -1, 0], l=[1, 0, 0])
    )
    assert infeasible.status == "infeasible" and not infeasible.HasField("eta")


SCENE = box_scene(n=500)
TASK = pivot_task(SCENE.points)


@pytest.mark.parametrize(
    ("request_msg", "code"),
    [
        (pb.PlanRequest(points=b"\x00" * 13, screw=pb.Screw(axis=[0, 0, 1], point=[0, 0, 0])), "invalid_points"),
        (request_for(SCENE.points[:10], TASK), "too_few_points"),
        (request_for(np.full((60, 3), np.nan), TASK), "invalid_points"),
        (
            pb.PlanRequest(
                points=np.asarray(SCENE.points, "<f4").tobytes(), screw=pb.Screw(axis=[0, 0, 3], point=[0, 0, 0])
            ),
            "invalid_screw",
        ),
        (request_for(SCENE.points, TASK, threshold=2.0), "invalid_input"),
        (request_for(np.c_[SCENE.points[:, :2], np.zeros(500)], TASK), "degenerate_cloud"),
        (request_for(box_scene(extents=(0.2, 0.12, 0.2), n=500).points, TASK), "object_too_wide"),
    ],
)
def test_bad_requests_are_invalid_argument_and_the_next_is_served(stub, request_msg, code):
    with pytest.raises(grpc.RpcError) as info:
        stub.Plan(request_msg, timeout=30)
    assert info.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert error_of(info.value)["code"] == code
    assert len(stub.Plan(request_for(SCENE.points, TASK), timeout=30).poses) > 0


def test_health_and_reflection(server):
    with grpc.insecure_channel(server.grpc) as channel:
        health = health_pb2_grpc.HealthStub(channel)
        for service in ("", "screwgrasp.v1.GraspPlanner"):
            status = health.Check(health_pb2.HealthCheckRequest(service=service), timeout=10).status
            assert status == health_pb2.HealthCheckResponse.SERVING
        refl = reflection_pb2_grpc.ServerReflectionStub(channel)
        replies = refl.ServerReflectionInfo(iter([reflection_pb2.ServerReflectionRequest(list_services="")]))
        names = {s.name for r in replies for s in r.list_services_response.service}
        assert "screwgrasp.v1.GraspPlanner" in names and "grpc.health.v1.Health" in names


def test_token_and_point_limit(loaded_state):
    settings = ServiceSettings(api_token="s3cret", max_points=100)
    with running_server(settings, loaded_state) as running, grpc.insecure_channel(running.grpc) as channel:
        stub = pb_grpc.GraspPlannerStub(channel)
        with pytest.raises(grpc.RpcError) as info:
            stub.Plan(request_for(SCENE.points, TASK), timeout=30)
        assert info.value.code() == grpc.StatusCode.UNAUTHENTICATED
        with pytest.raises(grpc.RpcError) as info:
            stub.Plan(request_for(SCENE.points, TASK), metadata=[("authorization", "Bearer s3cret")], timeout=30)
        assert info.value.code() == grpc.StatusCode.RESOURCE_EXHAUSTED
        assert error_of(info.value)["code"] == "payload_too_large"


# --- cloud conditioning options and the cloud report --------------------------------------------


def test_cloud_options_reach_plan_options_over_grpc():
    from service.convert import plan_params_to_domain
    from service.grpc.convert import plan_params_from_proto
    from service.planner.types import PlanOptions

    msg = request_for(SCENE.points[:60], TASK, cloud_filter="none", segment="auto", object_hint=[0.5, 0.1, 0.05])
    _, options = plan_params_to_domain(plan_params_from_proto(msg))
    assert options == PlanOptions(
        cloud_filter="none", segment="auto", object_hint=(0.5, 0.1, 0.05), env_contacts=options.env_contacts
    )
    params = plan_params_from_proto(request_for(SCENE.points[:60], TASK))
    assert not {"cloud_filter", "segment", "object_hint"} & params.model_fields_set  # unset: the HTTP defaults
    _, defaults = plan_params_to_domain(params)
    assert (defaults.cloud_filter, defaults.segment, defaults.object_hint) == ("robust", "none", None)


@pytest.mark.parametrize(
    ("extra", "field"),
    [
        ({"cloud_filter": "foo"}, "cloud_filter"),
        ({"segment": "manual"}, "segment"),
        ({"object_hint": [1.0]}, "object_hint"),
    ],
)
def test_bad_cloud_options_are_invalid_argument_naming_the_field(stub, extra, field):
    with pytest.raises(grpc.RpcError) as info:
        stub.Plan(request_for(SCENE.points, TASK, **extra), timeout=30)
    assert info.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    error = error_of(info.value)
    assert error["code"] == "invalid_input" and error["field"] == field


def test_no_object_found_maps_to_invalid_argument():
    from screwmetric.errors import NoObjectFoundError
    from service.grpc.server import grpc_code

    assert grpc_code(NoObjectFoundError("x")) == grpc.StatusCode.INVALID_ARGUMENT


@pytest.mark.parametrize("report", ["scene", "plain"])
def test_the_codec_carries_every_field_of_a_plan_body_both_ways(report):
    """Body -> message -> bytes -> message -> body gives the body back, to the bit (None and [] too)."""
    from service.convert import plan_result_to_body
    from service.grpc.convert import plan_response_to_proto
    from service.grpc.gen.screwgrasp.v1.wire_codec import message_to_body
    from tests.service.fakes import PLAIN_REPORT, SCENE_REPORT, plan_result

    body = plan_result_to_body(plan_result(SCENE_REPORT if report == "scene" else PLAIN_REPORT), "base")
    wire = pb.PlanResponse.FromString(plan_response_to_proto(body).SerializeToString())
    assert body["ros"] is None  # gRPC refuses format=ros, so the message has no ros to carry
    assert message_to_body(wire) == {k: v for k, v in body.items() if k != "ros"}
    assert {f.name for f in pb.CloudReport.DESCRIPTOR.fields} == set(body["cloud"])


def test_table_scene_without_an_object_is_no_object_found(stub):
    from tests.service.http.test_http import table_scene

    with pytest.raises(grpc.RpcError) as info:
        stub.Plan(request_for(table_scene(), TASK, segment="auto", object_hint=[0.5, 0.1, 0.05]), timeout=30)
    assert info.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert error_of(info.value)["code"] == "no_object_found"


def test_a_plan_waits_for_a_free_plan_slot_within_its_deadline(stub, loaded_state):
    """gRPC shares the process's plan slots with HTTP: with every slot held, a plan's wait ends at its deadline."""
    with contextlib.ExitStack() as held:
        for _ in range(loaded_state.plan_slots.slots):
            held.enter_context(loaded_state.plan_slots.hold(time.monotonic() + 5))
        with pytest.raises(grpc.RpcError) as info:
            stub.Plan(request_for(SCENE.points, TASK), timeout=0.3)
        assert info.value.code() == grpc.StatusCode.DEADLINE_EXCEEDED
    reply = stub.Plan(request_for(SCENE.points, TASK), timeout=30)  # the slots are free again
    assert len(reply.poses) > 0


def test_format_ros_is_refused_naming_the_field(stub):
    with pytest.raises(grpc.RpcError) as info:
        stub.Plan(request_for(SCENE.points, TASK, format="ros"), timeout=30)
    assert info.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert error_of(info.value)["field"] == "format"


def test_a_pointcloud2_plans_over_grpc_as_its_float32_points(stub):
    from service.ros import pointcloud2, pointcloud2_cdr

    holes = np.insert(SCENE.points.astype("<f4"), [3, 40], np.nan, axis=0)  # two invalid pixels
    cloud = pointcloud2_cdr(pointcloud2(holes, "camera_link", 2_000_000_005))
    as_cloud = request_for(SCENE.points[:0], TASK)
    as_cloud.points, as_cloud.pointcloud2 = b"", cloud
    a = stub.Plan(as_cloud, timeout=30)
    b = stub.Plan(request_for(SCENE.points, TASK, frame_id="camera_link"), timeout=30)
    assert a.frame_id == b.frame_id == "camera_link"
    assert len(a.poses) > 0 and [list(p.matrix) for p in a.poses] == [list(p.matrix) for p in b.poses]
    both = request_for(SCENE.points, TASK)
    both.pointcloud2 = cloud
    with pytest.raises(grpc.RpcError) as info:
        stub.Plan(both, timeout=30)
    assert error_of(info.value)["field"] == "points"


def test_a_named_gripper_travels_by_name_and_an_incomplete_inline_one_is_refused(stub):
    reply = stub.Plan(request_for(SCENE.points, TASK, gripper=pb.Gripper(name="robotiq_2f_140")), timeout=30)
    assert reply.gripper.name == "robotiq_2f_140" and reply.gripper.max_opening == pytest.approx(0.14)
    assert all(p.width <= 0.14 for p in reply.poses)
    with pytest.raises(grpc.RpcError) as info:
        stub.Plan(request_for(SCENE.points, TASK, gripper=pb.Gripper(name="lab_hand", max_opening=0.1)), timeout=30)
    assert info.value.code() == grpc.StatusCode.INVALID_ARGUMENT and error_of(info.value)["field"] == "gripper"
