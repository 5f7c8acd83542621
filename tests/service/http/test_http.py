"""The HTTP service through a real uvicorn server on loopback (DESIGN.md sections 7-9)."""

import io
import json
import time

import httpx
import numpy as np
import pytest

from screwgrasp.benchmarks.scenes import box_scene, pivot_task
from screwmetric.geometry import load_cloud
from service.schemas import PlanResponse
from service.settings import ServiceSettings
from tests.conftest import running_server


def query_for(task, **extra):
    items = [("screw_axis", ",".join(map(str, task.screw.l))), ("screw_point", ",".join(map(str, task.edge_mid)))]
    items += [("env_contact", ",".join(map(str, [*e.point, *e.normal]))) for e in task.env]
    items += [(k, str(v)) for k, v in extra.items()]
    return items


def json_body(points, task, **extra):
    return {
        "points": points.tolist(),
        "screw": {"axis": task.screw.l.tolist(), "point": task.edge_mid.tolist()},
        "env_contacts": [{"point": list(e.point), "normal": list(e.normal)} for e in task.env],
        **extra,
    }


def test_health_ready_model(client):
    assert client.get("/healthz").json() == {"status": "ok"}
    ready = client.get("/readyz")
    assert ready.status_code == 200 and ready.json() == {"ready": True, "model": "v2"}
    card = client.get("/v1/model").json()
    assert card["name"] == "v2" and len(card["sha256"]) == 64


@pytest.mark.parametrize("name", ["cheezit_cracker_box", "domino_sugar_box"])
def test_json_binary_and_npy_give_identical_poses(client, real_clouds_dir, name):
    points = load_cloud(real_clouds_dir / f"{name}.ply").points.astype(np.float32)
    task = pivot_task(points.astype(np.float64))
    as_json = client.post("/v1/plan", json=json_body(points.astype(np.float64), task, certify=True))
    binary = client.post(
        "/v1/plan",
        content=points.astype("<f4").tobytes(),
        params=query_for(task, certify="true"),
        headers={"content-type": "application/octet-stream"},
    )
    buffer = io.BytesIO()
    np.save(buffer, points)
    npy = client.post(
        "/v1/plan",
        content=buffer.getvalue(),
        params=query_for(task, certify="true"),
        headers={"content-type": "application/x-npy"},
    )
    bodies = []
    for response in (as_json, binary, npy):
        assert response.status_code == 200, response.text
        body = response.json()
        PlanResponse.model_validate(body)
        bodies.append(body)
        assert response.headers["x-request-id"]
    poses = [[(p["rank"], p["matrix"], p["contacts"], p["width"]) for p in b["poses"]] for b in bodies]
    assert poses[0] == poses[1] == poses[2]
    assert len(poses[0]) == 10
    assert bodies[0]["poses"][0]["certificate"]["status"] == "optimal"
    assert bodies[0]["region"] == bodies[1]["region"] == bodies[2]["region"]


def test_metric_route(client):
    body = {"c1": [0, -0.03, 0], "n1": [0, 1, 0], "c2": [0, 0.03, 0], "n2": [0, -1, 0], "l": [1, 0, 0]}
    response = client.post("/v1/metric", json=body)
    assert response.status_code == 200
    assert response.json()["eta"] == pytest.approx(0.39285, abs=1e-6)
    bad = client.post("/v1/metric", json={**body, "l": [0, 0, 2]})
    assert bad.status_code == 422 and bad.json()["error"]["code"] == "invalid_screw"


SCENE = box_scene(n=500)
TASK = pivot_task(SCENE.points)


@pytest.mark.parametrize(
    ("make", "status", "code"),
    [
        (lambda: {"json": json_body(np.zeros((0, 3)), TASK)}, 422, "too_few_points"),
        (lambda: {"json": json_body(SCENE.points[:49], TASK)}, 422, "too_few_points"),
        (lambda: {"json": {**json_body(SCENE.points, TASK), "points": [[1.0, 2.0]] * 60}}, 422, "invalid_input"),
        (lambda: {"json": {**json_body(SCENE.points, TASK), "bogus": 1}}, 422, "invalid_input"),
        (
            lambda: {"json": {**json_body(SCENE.points, TASK), "screw": {"axis": [0, 0, 3], "point": [0, 0, 0]}}},
            422,
            "invalid_screw",
        ),
        (
            lambda: {"json": {**json_body(SCENE.points, TASK), "screw": {"axis": [0, 0, 0], "point": [0, 0, 0]}}},
            422,
            "invalid_screw",
        ),
        (
            lambda: {"json": {**json_body(SCENE.points, TASK), "screw": {"l": [0, 0, 1], "m": [0, 0, 0.1]}}},
            422,
            "invalid_screw",
        ),
        (lambda: {"json": json_body(np.c_[SCENE.points[:, :2], np.zeros(500)], TASK)}, 422, "degenerate_cloud"),
        (lambda: {"json": json_body(box_scene(extents=(0.2, 0.12, 0.2), n=500).points, TASK)}, 422, "object_too_wide"),
        (
            lambda: {
                "content": b"\x00" * 13,
                "params": query_for(TASK),
                "headers": {"content-type": "application/octet-stream"},
            },
            422,
            "invalid_points",
        ),
        (
            lambda: {
                "content": np.full((60, 3), np.nan, "<f4").tobytes(),
                "params": query_for(TASK),
                "headers": {"content-type": "application/octet-stream"},
            },
            422,
            "invalid_points",
        ),
        (
            lambda: {
                "content": SCENE.points.astype("<f4").tobytes(),
                "params": [*query_for(TASK), ("nope", "1")],
                "headers": {"content-type": "application/octet-stream"},
            },
            422,
            "invalid_input",
        ),
        (
            lambda: {
                "content": b"not npy",
                "params": query_for(TASK),
                "headers": {"content-type": "application/x-npy"},
            },
            422,
            "invalid_points",
        ),
        (lambda: {"content": b"<xml/>", "headers": {"content-type": "text/xml"}}, 415, "unsupported_media_type"),
        (lambda: {"content": b"{not json", "headers": {"content-type": "application/json"}}, 422, "invalid_input"),
        (
            lambda: {
                "content": b"\x00" * (5 * 1024 * 1024),
                "params": query_for(TASK),
                "headers": {"content-type": "application/octet-stream"},
            },
            413,
            "payload_too_large",
        ),
    ],
)
def test_bad_input_gets_its_4xx_and_the_next_request_is_served(client, make, status, code):
    response = client.post("/v1/plan", **make())
    assert response.status_code == status, response.text
    error = response.json()["error"]
    assert error["code"] == code and error["message"]
    ok = client.post("/v1/plan", json=json_body(SCENE.points, TASK))
    assert ok.status_code == 200


def test_point_limit_is_413(loaded_state):
    with running_server(ServiceSettings(max_points=100), loaded_state) as running:
        url = running.url
        response = httpx.post(f"{url}/v1/plan", json=json_body(SCENE.points, TASK), timeout=30)
        assert response.status_code == 413 and response.json()["error"]["code"] == "payload_too_large"


def test_bearer_token(loaded_state):
    with running_server(ServiceSettings(api_token="s3cret"), loaded_state) as running:
        url = running.url
        body = json_body(SCENE.points, TASK)
        missing = httpx.post(f"{url}/v1/plan", json=body, timeout=30)
        assert missing.status_code == 401 and missing.json()["error"]["code"] == "unauthorized"
        wrong = httpx.post(f"{url}/v1/plan", json=body, headers={"authorization": "Bearer nope"}, timeout=30)
        assert wrong.status_code == 401
        right = httpx.post(f"{url}/v1/plan", json=body, headers={"authorization": "Bearer s3cret"}, timeout=30)
        assert right.status_code == 200
        assert httpx.get(f"{url}/healthz").status_code == 200  # probes need no token


def test_timeout_is_504(loaded_state):
    with running_server(ServiceSettings(request_timeout_s=0.0005), loaded_state) as running:
        url = running.url
        response = httpx.post(f"{url}/v1/plan", json=json_body(SCENE.points, TASK), timeout=30)
        assert response.status_code == 504 and response.json()["error"]["code"] == "timeout"


def test_not_ready_until_the_network_is_loaded():
    import threading

    from service.state import ServiceState

    release = threading.Event()

    class SlowState(ServiceState):
        def load(self, model: str, torch_threads: int = 1) -> None:
            release.wait(30)
            super().load(model, torch_threads)

    with running_server(ServiceSettings(), SlowState()) as running:
        url = running.url
        assert httpx.get(f"{url}/healthz").status_code == 200  # alive while loading
        assert httpx.get(f"{url}/readyz").status_code == 503
        early = httpx.post(f"{url}/v1/plan", json=json_body(SCENE.points, TASK), timeout=30)
        assert early.status_code == 503 and early.json()["error"]["code"] == "not_ready"
        release.set()
        for _ in range(300):
            if httpx.get(f"{url}/readyz").status_code == 200:
                break
            time.sleep(0.05)
        assert httpx.get(f"{url}/readyz").json()["ready"] is True
        assert httpx.post(f"{url}/v1/plan", json=json_body(SCENE.points, TASK), timeout=30).status_code == 200


def test_metrics_count_routes_and_statuses(client):
    client.get("/healthz")
    client.post("/v1/plan", json=json_body(SCENE.points, TASK))
    text = client.get("/metrics").text
    assert 'screwgrasp_requests_total{method="POST",route="/v1/plan",status="200"}' in text
    assert "screwgrasp_request_duration_seconds_bucket" in text
    assert 'screwgrasp_plan_stage_seconds_count{stage="score"}' in text


def test_openapi_describes_the_bodies(client):
    spec = client.get("/openapi.json").json()
    content = spec["paths"]["/v1/plan"]["post"]["requestBody"]["content"]
    assert set(content) == {"application/json", "application/octet-stream", "application/x-npy"}
    assert "PlanRequest" in spec["components"]["schemas"]
    assert json.dumps(spec)  # serialisable
