"""What a plan request costs besides the plan: each step of the HTTP binary path, in process.

Times (median of ``--repeats`` calls, ms) the client building the request, the service parsing
the binary body and its query (and the same points as a CDR-serialised PointCloud2), turning the
parameters into planner options, building the lean response body and encoding it with orjson,
and the client reading it back; the plan itself for scale. Run: ``.venv/bin/python bench/request_overhead.py [--json]``.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import orjson
from screwgrasp_client.bodies import build_plan_request
from screwgrasp_client.types import PlanResult

from screwmetric.geometry.synthetic import box_scene
from service.convert import plan_params_to_domain, plan_result_to_body, single_screw
from service.grpc.convert import plan_response_to_proto
from service.grpc.gen.screwgrasp.v1 import planner_pb2 as pb
from service.grpc.gen.screwgrasp.v1.wire_codec import message_to_body
from service.http.bodies import parse_plan
from service.planner.pipeline import network_scorer, plan
from service.ros import POINTCLOUD2_MEDIA_TYPE, pointcloud2, pointcloud2_cdr


def median_ms(fn: Callable[[], Any], repeats: int) -> float:
    """Median wall time of ``fn()`` over ``repeats`` calls after 3 warm-up calls, ms."""
    for _ in range(3):
        fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append((time.perf_counter() - start) * 1e3)
    return float(np.median(times))


def main() -> None:
    """Time each step and print them."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--points", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    import torch

    torch.set_num_threads(1)  # as the service runs
    scene = box_scene(n=args.points, noise=0.001)
    options = {
        "screw_axis": scene.screw.l,
        "screw_point": scene.edge_mid,
        "env_contacts": [(e.point, e.normal) for e in scene.env],
    }
    request = build_plan_request(scene.points, "binary", options)
    content, query = request["content"], request["params"]
    points, params = parse_plan(content, "application/octet-stream", query, 10**7)
    task, plan_options = plan_params_to_domain(params)
    screw = single_screw(task)
    scorer = network_scorer()
    result = plan(points, screw, plan_options, scorer=scorer)
    body = plan_result_to_body(result, "base")
    encoded = orjson.dumps(body, option=orjson.OPT_SERIALIZE_NUMPY)
    message = plan_response_to_proto(body).SerializeToString()
    cloud2 = pointcloud2_cdr(pointcloud2(scene.points, "camera", extra_bytes=4))  # x y z and 4 bytes of rgb
    steps = {
        "client_build_request": lambda: build_plan_request(scene.points, "binary", options),
        "parse_body_and_query": lambda: parse_plan(content, "application/octet-stream", query, 10**7),
        "parse_pointcloud2_and_query": lambda: parse_plan(cloud2, POINTCLOUD2_MEDIA_TYPE, query, 10**7),
        "params_to_options": lambda: plan_params_to_domain(params),
        "plan": lambda: plan(points, screw, plan_options, scorer=scorer),
        "response_body": lambda: plan_result_to_body(result, "base"),
        "orjson_encode": lambda: orjson.dumps(body, option=orjson.OPT_SERIALIZE_NUMPY),
        "client_read_response": lambda: PlanResult.from_json(orjson.loads(encoded)),
        "grpc_response_message": lambda: plan_response_to_proto(body).SerializeToString(),
        "grpc_client_read_message": lambda: message_to_body(pb.PlanResponse.FromString(message)),
    }
    out = {
        "points": args.points,
        "response_bytes": len(encoded),
        "ms": {name: median_ms(fn, args.repeats) for name, fn in steps.items()},
    }
    if args.json:
        print(json.dumps(out))
        return
    for name, ms in out["ms"].items():
        print(f"{name:24s} {ms:7.3f} ms")


if __name__ == "__main__":
    main()
