"""What grpcio itself costs a plan-sized call on this machine: no planner, no codec, no protobuf.

    .venv/bin/python bench/grpc_floor.py [--requests 100] [--busy-ms 10] [--json]

Starts a bare grpcio server in a child process (the service's thread-pool server, 8 threads, one
generic method handler on raw bytes) and times sequential calls from this process: a 240,000-byte
request (20,000 float32 points) answered with its first 7,000 bytes (a lean plan answer's size),
once answered at once (``echo``) and once after the handler has held the GIL in a Python loop of
numpy work for ``--busy-ms`` (``busy``, as a plan holds it). ``echo`` is the floor of one loopback
gRPC call; ``busy`` less ``--busy-ms`` is that floor with the server's thread busy meanwhile, what
``bench/service_latency.py``'s gRPC p50 pays on top of the plan before any of the project's code.
"""

from __future__ import annotations

import argparse
import json
import socket
import statistics
import subprocess
import sys
import time
from typing import Any

import grpc
import numpy as np

#: The answer's size: about a lean 10-pose plan response.
ANSWER_BYTES = 7000

SERVER = """
import sys, time
from concurrent import futures
import grpc, numpy as np

def echo(request, context):
    return request[:{answer}]

def busy(request, context):
    start, a = time.perf_counter(), np.zeros(10)
    while time.perf_counter() - start < {busy_s}:
        a = a + 1.0
    return request[:{answer}]

server = grpc.server(futures.ThreadPoolExecutor(max_workers=8))
methods = {{"Echo": grpc.unary_unary_rpc_method_handler(echo), "Busy": grpc.unary_unary_rpc_method_handler(busy)}}
server.add_generic_rpc_handlers((grpc.method_handlers_generic_handler("floor.Floor", methods),))
server.add_insecure_port("127.0.0.1:{port}")
server.start()
print("ready", flush=True)
server.wait_for_termination()
"""


def free_port() -> int:
    """A free TCP port on 127.0.0.1."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def time_calls(call: Any, payload: bytes, requests: int) -> list[float]:
    """Wall times of ``requests`` sequential calls after 10 warm-up calls, ms."""
    for _ in range(10):
        call(payload)
    times = []
    for _ in range(requests):
        start = time.perf_counter()
        call(payload)
        times.append((time.perf_counter() - start) * 1e3)
    return times


def main() -> None:
    """Start the bare server, time both methods and print medians and p99s."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--requests", type=int, default=100)
    parser.add_argument("--busy-ms", type=float, default=10.0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    port = free_port()
    code = SERVER.format(answer=ANSWER_BYTES, busy_s=args.busy_ms / 1e3, port=port)
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE)
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == b"ready"
        payload = np.random.default_rng(0).random(20000 * 3).astype(np.float32).tobytes()
        out: dict[str, Any] = {"request_bytes": len(payload), "answer_bytes": ANSWER_BYTES, "busy_ms": args.busy_ms}
        with grpc.insecure_channel(f"127.0.0.1:{port}") as channel:
            for name in ("Echo", "Busy"):
                times = time_calls(channel.unary_unary(f"/floor.Floor/{name}"), payload, args.requests)
                out[name.lower()] = {"p50_ms": statistics.median(times), "p99_ms": float(np.percentile(times, 99))}
    finally:
        proc.kill()
        proc.wait()
    out["busy_over_handler_ms"] = out["busy"]["p50_ms"] - args.busy_ms
    if args.json:
        print(json.dumps(out, indent=1))
        return
    print(f"echo: p50 {out['echo']['p50_ms']:.2f} ms, p99 {out['echo']['p99_ms']:.2f} ms")
    print(
        f"busy ({args.busy_ms:.0f} ms handler): p50 {out['busy']['p50_ms']:.2f} ms, "
        f"{out['busy_over_handler_ms']:.2f} ms over the handler"
    )


if __name__ == "__main__":
    main()
