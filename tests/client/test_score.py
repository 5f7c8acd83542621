"""The client's score(): the request it sends, and every transport answering alike on a real cloud."""

import asyncio
import json

import httpx
import numpy as np
import pytest
from screwgrasp_client import AsyncGraspClient, BadRequestError, GraspClient, GrpcGraspClient, ScoreResult
from screwgrasp_client.scoring import ScoredGrasp

from screwmetric.geometry import load_cloud
from screwmetric.geometry.pivot import pivot_task
from service.score_schemas import ScoredGraspOut, ScoreResponse


def test_score_sends_the_cloud_packed_and_the_grasps_as_matrices():
    seen = {}

    def handler(request: httpx.Request) -> httpx.Response:
        seen["path"] = request.url.path
        seen["body"] = json.loads(request.content)
        return httpx.Response(422, json={"error": {"code": "invalid_input", "message": "m", "field": "grasps"}})

    points = np.random.default_rng(0).normal(size=(100, 3)).astype(np.float32)
    grasps = np.stack([np.eye(4)] * 2)
    with GraspClient("http://svc", transport=httpx.MockTransport(handler)) as client, pytest.raises(BadRequestError):
        client.score(points, grasps, convention="gpd", widths=[0.05, 0.06], screw_axis=(1, 0, 0), screw_point=(0, 0, 0))
    body = seen["body"]
    assert seen["path"] == "/v1/score" and body["convention"] == "gpd"
    assert body["cloud"]["count"] == 100 and "points" not in body
    assert [g["width"] for g in body["grasps"]] == [0.05, 0.06]
    assert body["grasps"][0]["matrix"] == np.eye(4).tolist()
    assert body["screw"] == {"axis": [1.0, 0.0, 0.0], "point": [0.0, 0.0, 0.0]}


def test_the_client_reads_every_field_of_a_scored_grasp():
    fields = set(ScoredGraspOut.model_json_schema()["properties"])
    read = set(ScoredGrasp.__dataclass_fields__) | {"pose", "pregrasp"}
    assert fields == read - {"matrix", "pregrasp_matrix"}
    assert {"frame_id", "convention", "candidates", "object_frame", "bounding_box", "timing_ms"} <= set(
        ScoreResponse.model_json_schema()["properties"]
    )


@pytest.mark.parametrize("name", ["cheezit_cracker_box"])
def test_every_transport_scores_a_real_cloud_alike(server, real_clouds_dir, name):
    points = load_cloud(real_clouds_dir / f"{name}.ply").points.astype(np.float32)
    task = pivot_task(points.astype(np.float64))
    args = dict(
        screw_axis=task.screw.l, screw_point=task.edge_mid, env_contacts=[(e.point, e.normal) for e in task.env]
    )
    with GraspClient(server.url) as client:
        plan = client.plan(points, max_poses=8, **args)
    above = plan.poses[0].matrix.copy()
    above[:3, 3] -= 0.3 * above[:3, 2]  # 30 cm back along the approach: the fingers meet nothing
    grasps = np.stack([p.matrix for p in plan.poses] + [above])
    with GraspClient(server.url) as binary, GraspClient(server.url, encoding="json") as as_json:
        results: list[ScoreResult] = [binary.score(points, grasps, **args), as_json.score(points, grasps, **args)]

    async def run_async() -> ScoreResult:
        async with AsyncGraspClient(server.url) as client:
            return await client.score(points, grasps, **args)

    results.append(asyncio.run(run_async()))
    with GrpcGraspClient(server.grpc) as grpc_client:
        results.append(grpc_client.score(points, grasps, **args))
    first = results[0]
    assert len(first.candidates) == len(grasps)
    last = first.candidates[-1]
    assert last.index == len(grasps) - 1 and last.reason == "no_contact" and np.isnan(last.contacts).all()
    # the plan's own poses close on the object: its measured box faces, the opening within the hand's
    planned = [c for c in first.candidates if c.index < len(plan.poses)]
    assert sum(c.graspable for c in planned) >= len(planned) - 1
    assert first.best is not None and first.best.eta == max(c.eta for c in first.candidates if c.eta is not None)
    for other in results[1:]:
        for a, b in zip(first.candidates, other.candidates, strict=True):
            assert (a.index, a.rank, a.reason, a.status) == (b.index, b.rank, b.reason, b.status)
            assert a.eta == (None if b.eta is None else pytest.approx(b.eta, rel=1e-9))  # the solver's last digits
            np.testing.assert_array_equal(a.matrix, b.matrix)
            np.testing.assert_array_equal(a.contacts, b.contacts)
