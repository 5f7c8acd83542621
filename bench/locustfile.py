"""Locust load test: clients posting binary 20,000-point plans to a running service.

Run through ``bench/load_test.sh USERS SECONDS WORKERS`` (it starts the service on loopback), or
``locust -f bench/locustfile.py --headless -u 16 -r 16 -t 60s --host http://127.0.0.1:8000``.

Each user sends the same synthetic box (float32 body, pivot screw in the query) back to back.
"""

from __future__ import annotations

from locust import HttpUser, constant, task
from screwgrasp_client.bodies import build_plan_request

from screwmetric.geometry.synthetic import box_scene

_SCENE = box_scene(n=20000, noise=0.001)
_REQUEST = build_plan_request(
    _SCENE.points,
    "binary",
    {
        "screw_axis": _SCENE.screw.l,
        "screw_point": _SCENE.edge_mid,
        "env_contacts": [(e.point, e.normal) for e in _SCENE.env],
    },
)


class PlanUser(HttpUser):
    """One robot controller asking for plans as fast as the service answers."""

    wait_time = constant(0)

    @task
    def plan(self) -> None:
        """POST /v1/plan with the binary cloud."""
        with self.client.post(
            "/v1/plan",
            data=_REQUEST["content"],
            params=_REQUEST["params"],
            headers=_REQUEST["headers"],
            name="/v1/plan (binary, 20k points)",
            catch_response=True,
        ) as response:
            if response.status_code != 200 or not response.json()["poses"]:
                response.failure(f"status {response.status_code}")
