"""The client library: transports injected, then a real server over HTTP and gRPC."""

import ast
import asyncio
import json
from pathlib import Path

import httpx
import numpy as np
import pytest
from screwgrasp_client import (
    AsyncGraspClient,
    AuthenticationError,
    BadRequestError,
    GraspClient,
    GrpcGraspClient,
    PayloadTooLargeError,
    ServiceUnavailableError,
    TransportError,
)
from screwgrasp_client.types import PlanResult, Pose

from screwgrasp.benchmarks.scenes import pivot_task
from screwmetric.geometry import load_cloud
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
    }
    assert used <= pose_fields
    assert {"frame_id", "poses", "region", "bounding_box", "object_frame", "model", "timing_ms"} <= set(
        PlanResponse.model_json_schema()["properties"]
    )
    assert set(Pose.__dataclass_fields__) - {"pregrasp_matrix"} == used


def test_client_agrees_with_the_proto():
    from screwgrasp_client._gen.screwgrasp.v1 import planner_pb2 as client_pb

    from service.grpc.gen.screwgrasp.v1 import planner_pb2 as server_pb

    for name in ("PlanRequest", "PlanResponse", "Pose", "MetricRequest", "MetricResponse"):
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
    assert len(first.poses) == 10 and first.poses[0].certificate.status == "optimal"
    for other in results[1:]:
        for a, b in zip(first.poses, other.poses, strict=True):
            assert a.rank == b.rank
            np.testing.assert_array_equal(a.matrix, b.matrix)
            np.testing.assert_array_equal(a.contacts, b.contacts)
            np.testing.assert_array_equal(a.quaternion_xyzw, b.quaternion_xyzw)
        np.testing.assert_array_equal(first.region_indices, other.region_indices)
    pose = first.poses[0]
    assert pose.matrix.shape == (4, 4) and pose.quaternion_xyzw.shape == (4,)
    np.testing.assert_allclose(pose.matrix[:3, 3], pose.position)
    np.testing.assert_allclose(pose.pregrasp_matrix[:3, 3], pose.pregrasp_position)


def test_grpc_client_maps_errors(server):
    with GrpcGraspClient(server.grpc) as client, pytest.raises(BadRequestError) as info:
        client.plan(np.zeros((10, 3)), screw_axis=(0, 0, 1), screw_point=(0, 0, 0))
    assert info.value.code == "too_few_points"
    assert json.dumps(info.value.message)
