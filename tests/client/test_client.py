"""The client library: transports injected, then a real server over HTTP and gRPC."""

import ast
import asyncio
import dataclasses
import json
from pathlib import Path

import httpx
import numpy as np
import pytest
from screwgrasp_client import (
    AsyncGraspClient,
    AuthenticationError,
    BadRequestError,
    CloudReport,
    GraspClient,
    GraspServiceError,
    GrpcGraspClient,
    PayloadTooLargeError,
    PoseChecks,
    ServiceUnavailableError,
    TransportError,
)
from screwgrasp_client.types import PlanResult, Pose, SupportPlane

from screwmetric.geometry import load_cloud
from screwmetric.geometry.pivot import pivot_task
from screwmetric.geometry.synthetic import box_scene
from service.planner.pipeline import plan
from service.planner.types import PlanOptions
from service.schemas import PlanResponse, PoseOut

CLIENT_DIR = Path(__file__).resolve().parents[2] / "client" / "screwgrasp_client"


def mock(handler):
    return httpx.MockTransport(handler)


def test_binary_request_shape_and_retry_on_503():
    seen = []

    def handler(request: httpx.Request) -> httpx.Response:
        seen.append(request)
        if len(seen) < 3:
            return httpx.Response(503, json={"error": {"code": "not_ready", "message": "loading", "field": None}})
        return httpx.Response(200, json={"eta": 0.5, "status": "optimal", "forces": None})

    with GraspClient("http://svc", transport=mock(handler), retries=3) as client:
        result = client.metric(c1=[0, 0, 0], n1=[0, 1, 0], c2=[0, 0.1, 0], n2=[0, -1, 0], l=[1, 0, 0])
    assert result.eta == 0.5 and len(seen) == 3
    with GraspClient("http://svc", transport=mock(handler), retries=0) as client:
        seen.clear()
        with pytest.raises(ServiceUnavailableError):
            client.metric(c1=[0, 0, 0], n1=[0, 1, 0], c2=[0, 0.1, 0], n2=[0, -1, 0], l=[1, 0, 0])


def test_plan_sends_float32_bytes_with_query_parameters():
    captured = {}

    def handler(request: httpx.Request) -> httpx.Response:
        captured["request"] = request
        return httpx.Response(422, json={"error": {"code": "invalid_screw", "message": "bad", "field": "screw"}})

    points = np.arange(300, dtype=np.float64).reshape(100, 3) / 100
    env = [((1, 2, 3), (0, 0, 1))]
    client = GraspClient("http://svc", transport=mock(handler), token="tok")
    with client, pytest.raises(BadRequestError) as info:
        client.plan(points, screw_axis=(0, 0, 1), screw_point=(0, 0, 0), env_contacts=env, certify=True)
    assert info.value.code == "invalid_screw" and info.value.field == "screw" and info.value.status == 422
    request = captured["request"]
    assert request.headers["content-type"] == "application/octet-stream"
    assert request.headers["authorization"] == "Bearer tok"
    np.testing.assert_array_equal(np.frombuffer(request.content, "<f4").reshape(-1, 3), points.astype(np.float32))
    query = dict(request.url.params.multi_items())
    assert query["screw_axis"] == "0.0,0.0,1.0" and query["certify"] == "true"
    assert query["env_contact"] == "1.0,2.0,3.0,0.0,0.0,1.0"


@pytest.mark.parametrize(("status", "kind"), [(401, AuthenticationError), (413, PayloadTooLargeError)])
def test_status_mapping(status, kind):
    def handler(request):
        return httpx.Response(status, json={"error": {"code": "x", "message": "m", "field": None}})

    with GraspClient("http://svc", transport=mock(handler)) as client, pytest.raises(kind):
        client.model()


def test_connection_errors_are_retried_then_raised():
    calls = []

    def handler(request):
        calls.append(1)
        raise httpx.ConnectError("refused")

    with GraspClient("http://svc", transport=mock(handler), retries=2) as client, pytest.raises(TransportError):
        client.model()
    assert len(calls) == 3


def test_client_imports_nothing_of_the_server_or_heavy_libraries():
    banned = {"torch", "open3d", "pybullet", "cvxpy", "clarabel", "service", "models", "screwmetric", "screwgrasp"}
    for path in CLIENT_DIR.rglob("*.py"):
        if "_gen" in path.parts:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import | ast.ImportFrom) and not getattr(node, "level", 0):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                assert not {n.split(".")[0] for n in names} & banned, (path, names)


def test_client_parses_every_field_the_server_schema_defines():
    # One source of truth: the server's OpenAPI schema; the client reads each field it needs from it.
    pose_fields = set(PoseOut.model_json_schema()["properties"])
    used = {
        "rank",
        "score",
        "matrix",
        "position",
        "quaternion_xyzw",
        "pregrasp_position",
        "pregrasp_quaternion_xyzw",
        "approach",
        "closing",
        "width",
        "contacts",
        "approach_face",
        "certificate",
        "eta",
    }
    assert used <= pose_fields
    assert {"frame_id", "poses", "region", "bounding_box", "object_frame", "model", "timing_ms"} <= set(
        PlanResponse.model_json_schema()["properties"]
    )
    assert set(Pose.__dataclass_fields__) - {"pregrasp_matrix"} == used


def test_client_agrees_with_the_proto():
    from screwgrasp_client._gen.screwgrasp.v1 import planner_pb2 as client_pb

    from service.grpc.gen.screwgrasp.v1 import planner_pb2 as server_pb

    for name in (
        "PlanRequest",
        "PlanResponse",
        "Pose",
        "MetricRequest",
        "MetricResponse",
        "CloudReport",
        "SupportPlane",
    ):
        mine = {f.name: f.number for f in client_pb.DESCRIPTOR.message_types_by_name[name].fields}
        theirs = {f.name: f.number for f in server_pb.DESCRIPTOR.message_types_by_name[name].fields}
        assert mine == theirs, name
    pose_proto = {f.name for f in client_pb.DESCRIPTOR.message_types_by_name["Pose"].fields}
    assert set(PoseOut.model_json_schema()["properties"]) == pose_proto


@pytest.mark.parametrize("name", ["cheezit_cracker_box", "domino_sugar_box"])
def test_all_clients_against_the_real_server(server, real_clouds_dir, name):
    points = load_cloud(real_clouds_dir / f"{name}.ply").points.astype(np.float32)
    task = pivot_task(points.astype(np.float64))
    args = dict(
        screw_axis=task.screw.l,
        screw_point=task.edge_mid,
        env_contacts=[(e.point, e.normal) for e in task.env],
        certify=True,
    )
    with GraspClient(server.url) as binary, GraspClient(server.url, encoding="json") as as_json:
        results: list[PlanResult] = [binary.plan(points, **args), as_json.plan(points, **args)]
        assert binary.ready() and binary.model()["name"] == "v2"

    async def run_async() -> PlanResult:
        async with AsyncGraspClient(server.url) as client:
            return await client.plan(points, **args)

    results.append(asyncio.run(run_async()))
    with GrpcGraspClient(server.grpc) as grpc_client:
        results.append(grpc_client.plan(points, **args))
        metric = grpc_client.metric(c1=[0, -0.03, 0], n1=[0, 1, 0], c2=[0, 0.03, 0], n2=[0, -1, 0], l=[1, 0, 0])
        assert metric.eta == pytest.approx(0.39285, abs=1e-6)
    first = results[0]
    assert 1 <= len(first.poses) <= 10 and first.poses[0].certificate.status == "optimal"
    for other in results[1:]:
        for a, b in zip(first.poses, other.poses, strict=True):
            assert a.rank == b.rank
            np.testing.assert_array_equal(a.matrix, b.matrix)
            np.testing.assert_array_equal(a.contacts, b.contacts)
            np.testing.assert_array_equal(a.quaternion_xyzw, b.quaternion_xyzw)
        np.testing.assert_array_equal(first.region_indices, other.region_indices)
        assert cloud_dict(first.cloud) == cloud_dict(other.cloud)
    assert first.cloud.received == points.shape[0] and first.cloud.segment == "none"
    pose = first.poses[0]
    assert pose.matrix.shape == (4, 4) and pose.quaternion_xyzw.shape == (4,)
    np.testing.assert_allclose(pose.matrix[:3, 3], pose.position)
    np.testing.assert_allclose(pose.pregrasp_matrix[:3, 3], pose.pregrasp_position)


def test_grpc_client_maps_errors(server):
    with GrpcGraspClient(server.grpc) as client, pytest.raises(BadRequestError) as info:
        client.plan(np.zeros((10, 3)), screw_axis=(0, 0, 1), screw_point=(0, 0, 0))
    assert info.value.code == "too_few_points"
    # Word for word what HTTP answers to the same request, with the count and the minimum in it.
    with GraspClient(server.url) as http, pytest.raises(BadRequestError) as over_http:
        http.plan(np.zeros((10, 3)), screw_axis=(0, 0, 1), screw_point=(0, 0, 0))
    grpc_error, http_error = info.value, over_http.value
    assert (grpc_error.message, grpc_error.field, grpc_error.status) == (
        http_error.message,
        http_error.field,
        http_error.status,
    )
    assert "has 10 points; at least 50 are needed" in grpc_error.message


# --- cloud conditioning options and PlanResult.cloud ---------------------------------------------

CLOUD_ARGS = dict(cloud_filter="none", segment="auto", object_hint=np.array([0.5, 0.1, 0.05]))


def cloud_dict(report: CloudReport) -> dict:
    """A client CloudReport as plain data (arrays as lists), for comparing across transports."""
    out = dataclasses.asdict(report)
    if out["support_plane"] is not None:
        out["support_plane"]["normal"] = out["support_plane"]["normal"].tolist()
    return out


def fake_plan_body(report=None):
    from service.convert import plan_result_to_body
    from tests.service.fakes import SCENE_REPORT, plan_result

    return plan_result_to_body(plan_result(report or SCENE_REPORT), "base")


def capture(body):
    seen = []

    def handler(request: httpx.Request) -> httpx.Response:
        seen.append(request)
        return httpx.Response(200, json=body)

    return seen, mock(handler)


def test_binary_plan_sends_the_cloud_options_in_the_query():
    seen, transport = capture(fake_plan_body())
    with GraspClient("http://svc", transport=transport) as client:
        client.plan(np.zeros((60, 3)), screw_axis=(0, 0, 1), screw_point=(0, 0, 0), **CLOUD_ARGS)
    query = dict(seen[0].url.params.multi_items())
    assert query["object_hint"] == "0.5,0.1,0.05"
    assert query["cloud_filter"] == "none" and query["segment"] == "auto"
    with GraspClient("http://svc", transport=transport) as client:
        client.plan(np.zeros((60, 3)), screw_axis=(0, 0, 1), screw_point=(0, 0, 0))
    assert not {"object_hint", "cloud_filter", "segment"} & set(seen[1].url.params)  # unset: the defaults


def test_json_plan_sends_the_cloud_options_in_the_body():
    seen, transport = capture(fake_plan_body())
    with GraspClient("http://svc", transport=transport, encoding="json") as client:
        client.plan(np.zeros((60, 3)), screw_axis=(0, 0, 1), screw_point=(0, 0, 0), **CLOUD_ARGS)
    body = json.loads(seen[0].content)
    assert body["object_hint"] == [0.5, 0.1, 0.05]
    assert (body["cloud_filter"], body["segment"]) == ("none", "auto")


def test_async_plan_sends_the_cloud_options():
    seen, _ = capture(fake_plan_body())
    body = fake_plan_body()

    async def handler(request: httpx.Request) -> httpx.Response:
        seen.append(request)
        return httpx.Response(200, json=body)

    async def run() -> PlanResult:
        async with AsyncGraspClient("http://svc", transport=httpx.MockTransport(handler)) as client:
            return await client.plan(np.zeros((60, 3)), screw_axis=(0, 0, 1), screw_point=(0, 0, 0), **CLOUD_ARGS)

    result = asyncio.run(run())
    query = dict(seen[0].url.params.multi_items())
    assert query["object_hint"] == "0.5,0.1,0.05" and query["segment"] == "auto"
    assert result.cloud.segment == "auto"


@pytest.mark.parametrize("hint", [(0.5, 0.1), [[0.5, 0.1, 0.05, 1.0]]])
def test_object_hint_must_be_three_numbers(hint):
    seen, transport = capture(fake_plan_body())
    with GraspClient("http://svc", transport=transport) as client, pytest.raises(GraspServiceError) as info:
        client.plan(np.zeros((60, 3)), screw_axis=(0, 0, 1), screw_point=(0, 0, 0), object_hint=hint)
    assert info.value.field == "object_hint" and not seen


def test_plan_result_parses_the_cloud_report():
    _, transport = capture(fake_plan_body())
    with GraspClient("http://svc", transport=transport) as client:
        result = client.plan(np.zeros((60, 3)), screw_axis=(0, 0, 1), screw_point=(0, 0, 0))
    cloud = result.cloud
    assert isinstance(cloud, CloudReport)
    assert (cloud.received, cloud.kept, cloud.outliers, cloud.support, cloud.other, cloud.clusters) == (
        5200,
        3905,
        17,
        1203,
        75,
        2,
    )
    assert (cloud.cloud_filter, cloud.segment, cloud.estimator, cloud.noise_m) == (
        "robust",
        "auto",
        "edge_fit",
        0.00093,
    )
    assert cloud.support_plane is not None
    np.testing.assert_array_equal(cloud.support_plane.normal, [0.0, 0.6, 0.8])
    assert cloud.support_plane.normal.dtype == np.float64
    assert (cloud.support_plane.offset, cloud.support_plane.points) == (-0.012, 1203)

    from tests.service.fakes import PLAIN_REPORT

    plain = CloudReport.from_json(fake_plan_body(PLAIN_REPORT)["cloud"])
    assert plain.noise_m is None and plain.support_plane is None


def test_client_cloud_report_covers_the_server_schema():
    from service.schemas import CloudReportOut, SupportPlaneOut

    assert list(CloudReport.__dataclass_fields__) == list(CloudReportOut.model_json_schema()["properties"])
    assert list(SupportPlane.__dataclass_fields__) == list(SupportPlaneOut.model_json_schema()["properties"])
    assert "cloud" in PlanResponse.model_json_schema()["properties"]


@pytest.mark.parametrize("report", ["scene", "plain"])
def test_grpc_client_reads_the_body_http_answers(report):
    """The client's codec gives back the service's body exactly (int64 as int, unset as None)."""
    from screwgrasp_client._gen.screwgrasp.v1 import planner_pb2 as client_pb
    from screwgrasp_client._gen.screwgrasp.v1.wire_codec import message_to_body

    from service.grpc.convert import plan_response_to_proto
    from tests.service.fakes import PLAIN_REPORT, SCENE_REPORT

    body = fake_plan_body(SCENE_REPORT if report == "scene" else PLAIN_REPORT)
    reply = client_pb.PlanResponse.FromString(plan_response_to_proto(body).SerializeToString())
    assert message_to_body(reply) == {k: v for k, v in body.items() if k != "ros"}  # gRPC has no format=ros
    assert cloud_dict(PlanResult.from_json(message_to_body(reply)).cloud) == cloud_dict(
        PlanResult.from_json(body).cloud
    )


def test_grpc_client_sends_the_cloud_options(monkeypatch):
    sent = []

    class StopError(Exception):
        pass

    def fake_call(self, method, request):
        sent.append(request)
        raise StopError

    monkeypatch.setattr(GrpcGraspClient, "_call", fake_call)
    with GrpcGraspClient("127.0.0.1:1") as client, pytest.raises(StopError):
        client.plan(np.zeros((60, 3)), screw_axis=(0, 0, 1), screw_point=(0, 0, 0), **CLOUD_ARGS)
    request = sent[0]
    assert list(request.object_hint) == [0.5, 0.1, 0.05]
    assert request.HasField("cloud_filter") and request.cloud_filter == "none"
    assert request.HasField("segment") and request.segment == "auto"
    with GrpcGraspClient("127.0.0.1:1") as client, pytest.raises(GraspServiceError) as info:
        client.plan(np.zeros((60, 3)), screw_axis=(0, 0, 1), screw_point=(0, 0, 0), object_hint=(1, 2))
    assert info.value.field == "object_hint"


def table_and_box(seed=3):
    """A 16 x 6 x 21 cm box (1 mm noise) standing on a 50 x 50 cm table: a scene crop, request frame."""
    scene = box_scene(n=4000, seed=seed, noise=0.001)
    rng = np.random.default_rng(seed)
    xy = rng.uniform([0.25, -0.15], [0.75, 0.35], (6000, 2))
    local = (xy - scene.center[:2]) @ scene.rotation[:2, :2]  # table points under the box are hidden
    visible = np.any(np.abs(local) > scene.extents[:2] / 2, axis=1)
    table = np.c_[xy[visible], rng.normal(0.0, 0.001, int(visible.sum()))]
    return scene, np.vstack([scene.points, table]).astype(np.float32)  # the same points on every encoding


def test_every_transport_reports_the_same_cloud_for_a_scene_crop(server):
    scene, points = table_and_box()
    args = dict(
        screw_axis=scene.screw.l,
        screw_point=scene.edge_mid,
        env_contacts=[(e.point, e.normal) for e in scene.env],
        segment="auto",
        object_hint=scene.center,
    )
    with GraspClient(server.url) as binary, GraspClient(server.url, encoding="json") as as_json:
        results = [binary.plan(points, **args), as_json.plan(points, **args)]
    with GrpcGraspClient(server.grpc) as grpc_client:
        results.append(grpc_client.plan(points, **args))
    clouds = [cloud_dict(r.cloud) for r in results]
    assert clouds[0] == clouds[1] == clouds[2]
    cloud = results[0].cloud
    assert cloud.received == points.shape[0]
    assert cloud.received == cloud.kept + cloud.outliers + cloud.support + cloud.other
    assert (cloud.segment, cloud.cloud_filter) == ("auto", "robust")
    assert cloud.support > 0 and cloud.support_plane is not None
    assert cloud.support_plane.normal @ np.array([0.0, 0.0, 1.0]) > np.cos(np.radians(10))
    assert cloud.kept > 0.8 * scene.points.shape[0]


def test_include_travels_in_the_query_and_the_summary_is_read():
    from service.convert import plan_result_to_body
    from tests.service.fakes import SCENE_REPORT, plan_result

    body = plan_result_to_body(plan_result(SCENE_REPORT), "base", include=["point_scores", "region_points"])
    seen, transport = capture(body)
    with GraspClient("http://svc", transport=transport) as client:
        result = client.plan(
            np.zeros((60, 3)), screw_axis=(0, 0, 1), screw_point=(0, 0, 0), include=["region_points", "point_scores"]
        )
    assert seen[0].url.params.get_list("include") == ["region_points,point_scores"]
    assert result.include == ("region_points", "point_scores")  # the service's order
    assert result.region_count == 3 and result.region_indices.tolist() == [1, 2, 3]
    assert result.region_score_range == (0.75, 0.9)
    np.testing.assert_allclose(result.region_centroid, [0.5, 0.1, 0.15])
    assert result.point_scores.shape == (SCENE_REPORT.received,)
    assert np.count_nonzero(result.point_scores == -1.0) == SCENE_REPORT.received - 3  # the removed points


def test_the_lean_default_has_the_summary_and_no_point_lists():
    result = PlanResult.from_json(fake_plan_body())
    assert result.include == () and result.region_count == 3
    assert result.region_indices.size == 0 and result.point_scores.size == 0


def test_every_transport_answers_the_same_sequence(server):
    """A two-segment task (pivot, then a turn about the vertical) over binary, JSON and gRPC."""
    scene = box_scene(n=3000, seed=5, noise=0.001)
    points = scene.points.astype(np.float32)
    segments = [
        {
            "axis": scene.screw.l,
            "point": scene.edge_mid,
            "angle": 0.3,
            "env_contacts": [(e.point, e.normal) for e in scene.env],
        },
        {"axis": (0.0, 0.0, 1.0), "point": scene.center, "angle": -1.0},
    ]
    with GraspClient(server.url) as binary, GraspClient(server.url, encoding="json") as as_json:
        results = [binary.plan(points, screws=segments), as_json.plan(points, screws=segments)]
    with GrpcGraspClient(server.grpc) as grpc_client:
        results.append(grpc_client.plan(points, screws=segments))
    shapes = []
    for r in results:
        seq = r.sequence
        assert seq is not None and len(seq.segments) == 2
        assert seq.regrasps == len(seq.grasps) - 1 and seq.single_grasp == (seq.regrasps == 0)
        assert seq.grasps[0].first == 0 and seq.grasps[-1].last == 1
        np.testing.assert_allclose(seq.grasps[0].poses[0].matrix, r.poses[0].matrix, atol=1e-6)
        shapes.append([(g.first, g.last, g.region_cells, len(g.poses)) for g in seq.grasps])
        shapes[-1].append(tuple(s.scorer for s in seq.segments))
        # both turns tilt gravity in {O} (the second's axis, vertical at the start, is tilted by the
        # pivot): the pivot is scored at its start and end, the 1 rad turn every 0.5 rad
        assert seq.segments[0].turn_angles == pytest.approx((0.0, 0.3))
        assert seq.segments[1].turn_angles == pytest.approx((0.0, -0.5, -1.0))
    assert shapes[0] == shapes[1] == shapes[2]


def test_a_load_travels_on_every_transport(server):
    """The same loaded plan (scored by the exact SOCP, saying why) over binary, JSON and gRPC."""
    scene = box_scene(n=3000, seed=6, noise=0.001)
    points = scene.points.astype(np.float32)
    args = dict(
        screw_axis=scene.screw.l,
        screw_point=scene.edge_mid,
        env_contacts=[(e.point, e.normal) for e in scene.env],
        load={"mass": 0.9, "torque": -0.1 * np.asarray(scene.screw.l)},
        max_poses=3,
    )
    with GraspClient(server.url) as binary, GraspClient(server.url, encoding="json") as as_json:
        results = [binary.plan(points, **args), as_json.plan(points, **args)]
    with GrpcGraspClient(server.grpc) as grpc_client:
        results.append(grpc_client.plan(points, **args))
    for r in results:
        assert r.scorer == "socp" and r.scorer_reason is not None
        assert "mass" in r.scorer_reason and "external_torque" in r.scorer_reason
    for r in results[1:]:
        for a, b in zip(results[0].poses, r.poses, strict=True):
            np.testing.assert_allclose(a.matrix, b.matrix, atol=1e-6)


def test_a_contact_model_travels_on_every_transport(server):
    """A stronger grip (f_max 60 N) over binary, JSON and gRPC: outside the network's envelope, so exact."""
    scene = box_scene(n=3000, seed=6, noise=0.001)
    points = scene.points.astype(np.float32)
    env = [(e.point, e.normal) for e in scene.env]
    args = dict(
        screw_axis=scene.screw.l, screw_point=scene.edge_mid, env_contacts=env, max_poses=3, contact={"f_max": 60.0}
    )
    with GraspClient(server.url) as binary, GraspClient(server.url, encoding="json") as as_json:
        results = [binary.plan(points, **args), as_json.plan(points, **args)]
    with GrpcGraspClient(server.grpc) as grpc_client:
        results.append(grpc_client.plan(points, **args))
    for r in results:
        assert r.scorer == "socp" and "f_max" in (r.scorer_reason or "")
    for r in results[1:]:
        for a, b in zip(results[0].poses, r.poses, strict=True):
            np.testing.assert_allclose(a.matrix, b.matrix, atol=1e-6)


def test_every_transport_says_why_a_plan_has_no_pose(server):
    # A 74 mm box needs 84 mm of the Panda's 80 mm (5 mm clearance each side): no pose, and the
    # answer says every candidate was too wide, as the in-process plan counts them.
    scene = box_scene(extents=(0.2, 0.074, 0.12), n=3000, seed=2)
    points = scene.points.astype(np.float32)
    args = dict(
        screw_axis=scene.screw.l, screw_point=scene.edge_mid, env_contacts=[(e.point, e.normal) for e in scene.env]
    )
    with GraspClient(server.url) as binary, GraspClient(server.url, encoding="json") as as_json:
        results = [binary.plan(points, **args), as_json.plan(points, **args)]
    with GrpcGraspClient(server.grpc) as grpc_client:
        results.append(grpc_client.plan(points, **args))
    expected = plan(points.astype(np.float64), scene.screw, PlanOptions(env_contacts=scene.env)).pose_checks
    assert expected.candidates > 0 and expected.too_wide == expected.candidates
    for result in results:
        assert result.poses == []
        assert result.pose_checks == PoseChecks(**expected.to_dict())
