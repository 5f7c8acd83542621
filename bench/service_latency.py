"""Loopback latency of the service for a 20,000-point cloud: binary, JSON and gRPC.

Starts ``screwgrasp serve`` (one worker) on free loopback ports, waits for /readyz, then times
``--requests`` sequential plans per transport through the client library and prints medians and
p99s (``--json`` for a machine). Run: ``.venv/bin/python bench/service_latency.py --json``.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import time

import numpy as np
from screwgrasp_client import GraspClient, GrpcGraspClient

from screwmetric.geometry.synthetic import box_scene


def free_port() -> int:
    """A free TCP port on 127.0.0.1."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_server(port: int, grpc_port: int) -> subprocess.Popen[bytes]:
    """``screwgrasp serve`` in a subprocess, returned once /readyz answers 200."""
    env = {**os.environ, "SCREWGRASP_LOG_LEVEL": "WARNING"}
    cmd = [sys.executable, "-m", "screwgrasp", "serve", "--port", str(port), "--grpc-port", str(grpc_port)]
    cmd += ["--workers", "1"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with GraspClient(f"http://127.0.0.1:{port}") as client:
        deadline = time.time() + 120
        while not client.ready():
            if time.time() > deadline or proc.poll() is not None:
                proc.kill()
                raise RuntimeError("the service did not become ready")
            time.sleep(0.2)
    return proc


def main() -> None:
    """Time the three transports and print the numbers."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--points", type=int, default=20000)
    parser.add_argument("--requests", type=int, default=100)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    scene = box_scene(n=args.points, noise=0.001)
    plan_args = {
        "screw_axis": scene.screw.l,
        "screw_point": scene.edge_mid,
        "env_contacts": [(e.point, e.normal) for e in scene.env],
    }
    port, grpc_port = free_port(), free_port()
    proc = start_server(port, grpc_port)
    results: dict[str, dict[str, float]] = {}
    try:
        clients = {
            "binary": GraspClient(f"http://127.0.0.1:{port}"),
            "json": GraspClient(f"http://127.0.0.1:{port}", encoding="json"),
            "grpc": GrpcGraspClient(f"127.0.0.1:{grpc_port}"),
        }
        for name, client in clients.items():
            for _ in range(5):
                client.plan(scene.points, **plan_args)
            times = []
            for _ in range(args.requests):
                start = time.perf_counter()
                result = client.plan(scene.points, **plan_args)
                times.append((time.perf_counter() - start) * 1e3)
            assert len(result.poses) > 0
            results[name] = {
                "p50_ms": float(np.median(times)),
                "p99_ms": float(np.percentile(times, 99)),
                "server_total_ms": float(result.timing_ms["total"]),
            }
            client.close()
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    payload = {"points": args.points, "requests": args.requests, "transports": results}
    if args.json:
        print(json.dumps(payload))
    else:
        for name, r in results.items():
            server = r["server_total_ms"]
            print(f"{name:>6}: p50 {r['p50_ms']:.2f} ms, p99 {r['p99_ms']:.2f} ms (server plan {server:.2f} ms)")


if __name__ == "__main__":
    main()
