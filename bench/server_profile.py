"""Where a service worker's CPU goes under the load test: py-spy on the busiest worker, by part.

    .venv/bin/pip install py-spy   # a profiler, not a dependency of the project
    .venv/bin/python bench/server_profile.py [--users 32] [--seconds 20] [--rate 250] [--json]

Starts ``screwgrasp serve --workers 2``, drives it with the load test's locust file (binary
20,000-point plans, no wait) for ``--seconds`` plus a ramp, records the busiest worker process
with py-spy (every thread, idle ones left out) and sorts the samples by the part of the stack
they fall in: the planner, the plan use case's own work (options, the body, conversions), the
request body's parsing, uvicorn's and FastAPI's Python, the event loop's native code (uvloop,
httptools, the sockets) and the thread pool's hand-offs. Prints each part's share of the samples.
"""

from __future__ import annotations

import argparse
import json
import socket
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent

#: (part, a test on the stack's text and its leaf frame), the first that matches names the sample.
PARTS = (
    ("the planner", lambda stack, leaf: "/planner/" in stack),
    ("the plan use case (options, body, conversion)", lambda stack, leaf: "plan_body" in stack),
    ("the request body's parsing", lambda stack, leaf: "points_from_bytes" in stack or "bodies.py" in stack),
    ("the event loop's native code (uvloop, httptools, sockets)", lambda stack, leaf: leaf.startswith("Runner.run")),
    ("thread pool hand-offs", lambda stack, leaf: leaf.startswith("WorkerThread.run") or "threading.py" in leaf),
    ("uvicorn's Python", lambda stack, leaf: "uvicorn/" in stack),
    ("FastAPI and Starlette", lambda stack, leaf: "fastapi/" in stack or "starlette/" in stack),
    ("pydantic", lambda stack, leaf: "pydantic/" in stack),
)


def free_port() -> int:
    """A TCP port free on 127.0.0.1 at the time of asking."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def shares(raw: Path) -> dict[str, float]:
    """Each part's share of py-spy's raw (collapsed) samples, in PARTS order, then ``other``."""
    counts: Counter[str] = Counter()
    for line in raw.read_text().splitlines():
        stack, n = line.rsplit(" ", 1)
        leaf = stack.split(";")[-1]
        part = next((name for name, test in PARTS if test(stack, leaf)), "other")
        counts[part] += int(n)
    total = sum(counts.values()) or 1
    return {name: round(counts[name] / total, 3) for name in [*(p for p, _ in PARTS), "other"]}


def main() -> None:
    """Serve, load, record, sort, print."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--users", type=int, default=32)
    parser.add_argument("--seconds", type=int, default=20)
    parser.add_argument("--rate", type=int, default=250, help="py-spy's samples a second.")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    port = free_port()
    serve = [str(BIN / "python"), "-m", "screwgrasp", "serve", "--port", str(port), "--grpc-port", "0"]
    server = subprocess.Popen(
        [*serve, "--workers", "2"], cwd=ROOT, env={"SCREWGRASP_LOG_LEVEL": "WARNING", "PATH": str(BIN)}
    )
    try:
        url = f"http://127.0.0.1:{port}"
        for _ in range(600):
            try:
                if httpx.get(f"{url}/readyz").status_code == 200:
                    break
            except httpx.TransportError:
                pass
            time.sleep(0.2)
        time.sleep(3)  # both workers up
        locust = [str(BIN / "locust"), "-f", str(ROOT / "bench" / "locustfile.py"), "--headless", "--only-summary"]
        locust += ["-u", str(args.users), "-r", str(args.users), "-t", f"{args.seconds + 10}s", "--host", url]
        load = subprocess.Popen(locust, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(5)  # the ramp
        workers = subprocess.run(
            ["ps", "-o", "pid=", "--sort=-pcpu", "--ppid", str(server.pid)], capture_output=True, text=True, check=True
        ).stdout.split()
        with tempfile.TemporaryDirectory() as tmp:
            raw = Path(tmp) / "raw.txt"
            spy = [str(BIN / "py-spy"), "record", "-p", workers[0], "-d", str(args.seconds), "-r", str(args.rate)]
            subprocess.run([*spy, "--format", "raw", "-o", str(raw), "--nonblocking"], check=True, capture_output=True)
            result = shares(raw)
        load.wait()
    finally:
        server.terminate()
        server.wait()
    if args.json:
        print(json.dumps({"users": args.users, "seconds": args.seconds, "rate": args.rate, "shares": result}))
    else:
        for name, share in result.items():
            print(f"{100 * share:5.1f} %  {name}")


if __name__ == "__main__":
    main()
