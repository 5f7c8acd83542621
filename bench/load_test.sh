#!/usr/bin/env bash
# 16 concurrent clients for 60 s against `screwgrasp serve` on loopback, driven by locust.
#   bench/load_test.sh [USERS] [SECONDS] [WORKERS]
set -euo pipefail
cd "$(dirname "$0")/.."
users="${1:-16}"; seconds="${2:-60}"; workers="${3:-2}"
port=$(.venv/bin/python -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
mkdir -p out
SCREWGRASP_LOG_LEVEL=WARNING .venv/bin/screwgrasp serve --port "$port" --grpc-port 0 --workers "$workers" &
server=$!
trap 'kill $server 2>/dev/null; wait $server 2>/dev/null || true' EXIT
ok=0  # every worker must be ready: ask until 20 answers in a row are 200
for _ in $(seq 1 600); do
  if curl -sf "http://127.0.0.1:$port/readyz" >/dev/null; then ok=$((ok + 1)); else ok=0; fi
  [ "$ok" -ge 20 ] && break
  sleep 0.2
done
.venv/bin/locust -f bench/locustfile.py --headless -u "$users" -r "$users" -t "${seconds}s" \
  --host "http://127.0.0.1:$port" --csv out/locust --only-summary 2>&1 | tail -n 20
