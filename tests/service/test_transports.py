"""One plan, three transports: HTTP JSON, HTTP binary and gRPC answer the same body.

The oracle is the HTTP JSON body itself: every transport runs the same use case
(:mod:`service.usecases`) on the same points, so every field must be equal to the bit, but for
two that no transport decides: the stage timings' values (their keys must match), and the
certificates' SOCP solutions, which the conic solver reproduces only to about 1e-13 N m from one
solve to the next (the first solve of a process differs in the last bits, in-process too), so
they are compared to 1e-9. The points are float32 values so that the JSON (float64 text), binary
(float32) and gRPC (float32) encodings carry the same numbers.
"""

import grpc
import httpx
import numpy as np
import pytest
from screwgrasp_client import GraspClient, GrpcGraspClient

from screwmetric.geometry import load_cloud
from screwmetric.geometry.pivot import pivot_task
from service.grpc.gen.screwgrasp.v1 import planner_pb2 as pb
from service.grpc.gen.screwgrasp.v1 import planner_pb2_grpc as pb_grpc
from service.grpc.gen.screwgrasp.v1.wire_codec import body_to_message, message_to_body


def without_timings(body: dict) -> dict:
    """The body without ``ros``, the timings' keys only, certificates and etas apart (:func:`same_certificates`).

    The SOCP's answers reproduce to about 1e-12 between solves (Clarabel's reused workspace), so
    they are compared to 1e-9, the rest of the body exactly.
    """
    out = {k: v for k, v in body.items() if k != "ros"}  # null over HTTP, absent over gRPC (no format=ros there)
    assert body.get("ros") is None
    out["timing_ms"] = sorted(body["timing_ms"])
    out["poses"] = [{k: v for k, v in p.items() if k not in ("certificate", "eta")} for p in body["poses"]]
    return out


def same_certificates(a: dict, b: dict) -> None:
    for mine, theirs in zip(a["poses"], b["poses"], strict=True):
        assert (mine["eta"] is None) == (theirs["eta"] is None)
        if mine["eta"] is not None:
            np.testing.assert_allclose(mine["eta"], theirs["eta"], rtol=1e-9)
        x, y = mine["certificate"], theirs["certificate"]
        assert x["status"] == y["status"] == "optimal"
        np.testing.assert_allclose(x["eta"], y["eta"], rtol=1e-9)
        for fx, fy in zip(
            x["forces"]["fingers"] + x["forces"]["env"], y["forces"]["fingers"] + y["forces"]["env"], strict=True
        ):
            np.testing.assert_allclose(fx["force"], fy["force"], rtol=1e-9, atol=1e-9)


@pytest.fixture(scope="module")
def cloud(real_clouds_dir):
    points = load_cloud(real_clouds_dir / "cheezit_cracker_box.ply").points.astype(np.float32)
    task = pivot_task(points.astype(np.float64))
    env = [{"point": list(map(float, e.point)), "normal": list(map(float, e.normal))} for e in task.env]
    params = {
        "screw": {"axis": task.screw.l.tolist(), "point": task.edge_mid.tolist()},
        "env_contacts": env,
        "certify": True,
        "include": ["grid", "region_points", "point_scores"],
        "max_poses": 12,
    }
    return points, params


def test_json_binary_and_grpc_answer_identical_bodies(server, cloud):
    points, params = cloud
    as_json = httpx.post(
        f"{server.url}/v1/plan", json={"points": points.astype(np.float64).tolist(), **params}, timeout=60
    ).json()
    query = [
        ("screw_axis", ",".join(map(repr, params["screw"]["axis"]))),
        ("screw_point", ",".join(map(repr, params["screw"]["point"]))),
        *[("env_contact", ",".join(map(repr, e["point"] + e["normal"]))) for e in params["env_contacts"]],
        ("certify", "true"),
        ("include", "grid,region_points,point_scores"),
        ("max_poses", "12"),
    ]
    as_binary = httpx.post(
        f"{server.url}/v1/plan",
        params=query,
        content=np.ascontiguousarray(points, "<f4").tobytes(),
        headers={"content-type": "application/octet-stream"},
        timeout=60,
    ).json()
    request = body_to_message({**params, "points": np.ascontiguousarray(points, "<f4").tobytes()}, pb.PlanRequest())
    with grpc.insecure_channel(server.grpc) as channel:
        as_grpc = message_to_body(pb_grpc.GraspPlannerStub(channel).Plan(request, timeout=60))
    assert as_json["poses"] and as_json["poses"][0]["certificate"]["status"] == "optimal"
    assert without_timings(as_binary) == without_timings(as_json)
    assert without_timings(as_grpc) == without_timings(as_json)
    same_certificates(as_binary, as_json)
    same_certificates(as_grpc, as_json)


def test_the_clients_read_the_same_result_over_http_and_grpc(server, cloud):
    """The typed results (and so the trial files written from them) do not depend on the transport."""
    points, params = cloud
    kwargs = {
        "screw_axis": params["screw"]["axis"],
        "screw_point": params["screw"]["point"],
        "env_contacts": [(e["point"], e["normal"]) for e in params["env_contacts"]],
        "certify": True,
        "max_poses": 12,
    }
    with GraspClient(server.url) as http_client, GrpcGraspClient(server.grpc) as grpc_client:
        over_http = http_client.plan(points, **kwargs)
        over_grpc = grpc_client.plan(points, **kwargs)
    raw_http, raw_grpc = dict(over_http.raw), dict(over_grpc.raw)
    assert without_timings(raw_grpc) == without_timings(raw_http)
    same_certificates(raw_grpc, raw_http)
