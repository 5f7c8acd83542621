"""The HTTP service through a real uvicorn server on loopback (DESIGN.md sections 7-9)."""

import io
import json
import time

import httpx
import numpy as np
import pytest

from screwmetric.geometry import load_cloud
from screwmetric.geometry.pivot import pivot_task
from screwmetric.geometry.synthetic import box_scene
from service.errors import status_of
from service.ros import POINTCLOUD2_MEDIA_TYPE
from service.schemas import PlanRequest, PlanResponse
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
    assert 1 <= len(poses[0]) <= 10  # the default max_poses (the domino's region holds 9 the palm clears)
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


def test_timeout_is_504_and_deadline_exceeded_on_grpc_and_the_next_request_is_served(loaded_state):
    """Both transports stop a plan at the service's limit the same way, and serve the next request."""
    import grpc

    from service.grpc.gen.screwgrasp.v1 import planner_pb2 as pb
    from service.grpc.gen.screwgrasp.v1 import planner_pb2_grpc as pb_grpc
    from service.grpc.gen.screwgrasp.v1.wire_codec import body_to_message

    with running_server(ServiceSettings(request_timeout_s=0.0005), loaded_state) as running:
        body = json_body(SCENE.points, TASK)
        response = httpx.post(f"{running.url}/v1/plan", json=body, timeout=30)
        assert response.status_code == 504 and response.json()["error"]["code"] == "timeout"
        request = body_to_message(
            {**{k: v for k, v in body.items() if k != "points"}, "points": np.asarray(SCENE.points, "<f4").tobytes()},
            pb.PlanRequest(),
        )
        with grpc.insecure_channel(running.grpc) as channel, pytest.raises(grpc.RpcError) as info:
            pb_grpc.GraspPlannerStub(channel).Plan(request, timeout=30)
        assert info.value.code() == grpc.StatusCode.DEADLINE_EXCEEDED
        assert "timeout" in info.value.details()
        assert httpx.get(f"{running.url}/healthz").status_code == 200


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
    assert set(content) == {"application/json", "application/octet-stream", "application/x-npy", POINTCLOUD2_MEDIA_TYPE}
    # The documented JSON body is the schema the route validates with, field for field.
    documented = spec["components"]["schemas"]["PlanRequest"]
    assert set(documented["properties"]) == set(PlanRequest.model_fields)
    assert set(documented["required"]) == {n for n, f in PlanRequest.model_fields.items() if f.is_required()}


# --- cloud conditioning options (cloud_filter, segment, object_hint) and the cloud report -------

CLOUD_OPTIONS = {"cloud_filter": "none", "segment": "auto", "object_hint": "0.5,0.1,0.05"}


def _npy(points):
    buffer = io.BytesIO()
    np.save(buffer, np.asarray(points, dtype=np.float32))
    return buffer.getvalue()


@pytest.mark.parametrize("content_type", ["application/json", "application/octet-stream", "application/x-npy"])
def test_cloud_options_reach_plan_options_on_every_encoding(content_type):
    from service.convert import plan_params_to_domain
    from service.http.bodies import parse_plan
    from service.planner.types import PlanOptions

    points = SCENE.points[:60]
    if content_type == "application/json":
        extra = {"cloud_filter": "none", "segment": "auto", "object_hint": [0.5, 0.1, 0.05]}
        body, query = json.dumps(json_body(points, TASK, **extra)).encode(), []
    else:
        body = points.astype("<f4").tobytes() if content_type == "application/octet-stream" else _npy(points)
        query = query_for(TASK, **CLOUD_OPTIONS)
    parsed, params = parse_plan(body, content_type, query, max_points=1000)
    assert parsed.shape == (60, 3)
    _, options = plan_params_to_domain(params)
    expected = PlanOptions(
        cloud_filter="none", segment="auto", object_hint=(0.5, 0.1, 0.05), env_contacts=options.env_contacts
    )
    assert options == expected
    _, defaults = plan_params_to_domain(parse_plan(body, content_type, query_for(TASK), 1000)[1])
    if content_type != "application/json":
        assert (defaults.cloud_filter, defaults.segment, defaults.object_hint) == ("robust", "none", None)


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("cloud_filter", "foo"),
        ("segment", "manual"),
        ("object_hint", "0.5,0.1"),
        ("object_hint", "0.5,0.1,x"),
        ("object_hint", "0.5,0.1,nan"),
    ],
)
def test_bad_cloud_option_in_the_query_names_its_field(key, value):
    from screwmetric.errors import InvalidInputError
    from service.http.bodies import params_from_query

    with pytest.raises(InvalidInputError) as info:
        params_from_query([*query_for(TASK), (key, value)])
    assert info.value.field is not None and info.value.field.split(".")[0] == key  # object_hint.2 for a NaN
    assert status_of(info.value).http == 422


@pytest.mark.parametrize("encoding", ["json", "binary", "npy"])
def test_bad_cloud_filter_is_422_naming_the_field_on_the_server(client, encoding):
    if encoding == "json":
        kwargs = {"json": json_body(SCENE.points, TASK, cloud_filter="foo")}
    else:
        binary = encoding == "binary"
        kwargs = {
            "content": SCENE.points.astype("<f4").tobytes() if binary else _npy(SCENE.points),
            "params": query_for(TASK, cloud_filter="foo"),
            "headers": {"content-type": "application/octet-stream" if binary else "application/x-npy"},
        }
    response = client.post("/v1/plan", **kwargs)
    assert response.status_code == 422, response.text
    error = response.json()["error"]
    assert error["code"] == "invalid_input" and error["field"] == "cloud_filter"


def test_no_object_found_is_a_422():
    from screwmetric.errors import NoObjectFoundError
    from service.http.responses import error_response

    response = error_response(NoObjectFoundError("no object cluster", field="points"))
    assert response.status_code == 422
    assert json.loads(response.body)["error"] == {
        "code": "no_object_found",
        "message": "no object cluster",
        "field": "points",
    }


def table_scene(seed=7, strays=20):
    """A 40 x 40 cm table (z = 0, 1 mm noise) with ``strays`` points above it: no object on it."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform([0.3, -0.1], [0.7, 0.3], (3000, 2))
    table = np.c_[xy, rng.normal(0.0, 0.001, 3000)]
    above = rng.uniform([0.3, -0.1, 0.03], [0.7, 0.3, 0.2], (strays, 3))
    return np.vstack([table, above])


def test_scene_crop_without_an_object_is_no_object_found_and_the_next_is_served(client):
    points = table_scene()
    response = client.post(
        "/v1/plan",
        content=points.astype("<f4").tobytes(),
        params=query_for(TASK, segment="auto", object_hint="0.5,0.1,0.05"),
        headers={"content-type": "application/octet-stream"},
    )
    assert response.status_code == 422, response.text
    assert response.json()["error"]["code"] == "no_object_found"
    assert client.post("/v1/plan", json=json_body(SCENE.points, TASK)).status_code == 200


def test_cloud_report_is_identical_on_every_encoding(client, real_clouds_dir):
    points = load_cloud(real_clouds_dir / "cheezit_cracker_box.ply").points.astype(np.float32)
    task = pivot_task(points.astype(np.float64))
    as_json = client.post("/v1/plan", json=json_body(points.astype(np.float64), task, cloud_filter="robust"))
    binary = client.post(
        "/v1/plan",
        content=points.astype("<f4").tobytes(),
        params=query_for(task, cloud_filter="robust"),
        headers={"content-type": "application/octet-stream"},
    )
    npy = client.post(
        "/v1/plan",
        content=_npy(points),
        params=query_for(task, cloud_filter="robust"),
        headers={"content-type": "application/x-npy"},
    )
    clouds = []
    for response in (as_json, binary, npy):
        assert response.status_code == 200, response.text
        clouds.append(PlanResponse.model_validate(response.json()).model_dump(mode="json")["cloud"])
    assert clouds[0] == clouds[1] == clouds[2]
    cloud = clouds[0]
    assert cloud["received"] == points.shape[0]
    assert cloud["received"] == cloud["kept"] + cloud["outliers"] + cloud["support"] + cloud["other"]
    assert (cloud["cloud_filter"], cloud["segment"], cloud["clusters"]) == ("robust", "none", 1)
    assert cloud["support"] == cloud["other"] == 0 and cloud["support_plane"] is None
    unfiltered = client.post("/v1/plan", json=json_body(points.astype(np.float64), task, cloud_filter="none"))
    assert unfiltered.status_code == 200, unfiltered.text
    raw = unfiltered.json()["cloud"]
    assert raw["cloud_filter"] == "none" and raw["outliers"] == 0 and raw["kept"] == points.shape[0]
    assert raw["estimator"] == "min_max" and raw["noise_m"] is None
