#!/usr/bin/env bash
# 32 concurrent clients (the default) for 60 s against `screwgrasp serve` on loopback, driven by locust.
#   bench/load_test.sh [USERS] [SECONDS] [WORKERS]
# Writes out/locust_cpu.json: the load generator's share of the cores, and the server's CPU seconds
# (its processes', Linux /proc) per request. To serve another checkout (a side-by-side run against
# an earlier commit), run that checkout's own copy of this script, with this venv linked into it
# (ln -s "$PWD/.venv" /path/to/tree/.venv; bash /path/to/tree/bench/load_test.sh): PYTHONPATH alone
# does not do it, since `python -m` puts the working directory, this checkout, first on sys.path.
set -euo pipefail
cd "$(dirname "$0")/.."
users="${1:-32}"; seconds="${2:-60}"; workers="${3:-2}"
port=$(.venv/bin/python -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
mkdir -p out
SCREWGRASP_LOG_LEVEL=WARNING .venv/bin/python -m screwgrasp serve --port "$port" --grpc-port 0 --workers "$workers" &
server=$!
trap 'kill $server 2>/dev/null; wait $server 2>/dev/null || true' EXIT
ok=0  # every worker must be ready: ask until 20 answers in a row are 200
for _ in $(seq 1 600); do
  if curl -sf "http://127.0.0.1:$port/readyz" >/dev/null; then ok=$((ok + 1)); else ok=0; fi
  [ "$ok" -ge 20 ] && break
  sleep 0.2
done
# CPU ticks (user + system) of the server and its worker processes
server_ticks() { for p in $server $(pgrep -P "$server"); do awk '{print $14 + $15}' "/proc/$p/stat" 2>/dev/null; done | awk '{t += $1} END {print t + 0}'; }
ticks_before=$(server_ticks)
start=$(date +%s.%N)
.venv/bin/locust -f bench/locustfile.py --headless -u "$users" -r "$users" -t "${seconds}s" \
  --host "http://127.0.0.1:$port" --csv out/locust --only-summary 2>&1 | tail -n 20
end=$(date +%s.%N)
ticks_after=$(server_ticks)
# The load generator's CPU: the shell's reaped children (locust, curl; the server is not reaped yet).
times > out/locust_times.txt  # in this shell: a subshell has reaped no child
.venv/bin/python - "$start" "$end" "$(tail -n 1 out/locust_times.txt)" "$(getconf _NPROCESSORS_ONLN)" \
  "$((ticks_after - ticks_before))" "$(getconf CLK_TCK)" > out/locust_cpu.json <<'PY'
import csv, json, re, sys
start, end, children, cores = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3], int(sys.argv[4])
server_s = int(sys.argv[5]) / int(sys.argv[6])
cpu = sum(int(m) * 60 + float(s) for m, s in re.findall(r"(\d+)m([\d.]+)s", children))
wall = end - start
with open("out/locust_stats.csv") as f:
    requests = next(int(r["Request Count"]) for r in csv.DictReader(f) if r["Name"] == "Aggregated")
print(json.dumps({
    "wall_s": wall, "cpu_s": cpu, "cores": cores, "share_of_cores": cpu / (wall * cores),
    "server_cpu_s": server_s, "server_cpu_ms_per_request": 1e3 * server_s / max(1, requests),
}))
PY
echo "load generator: $(cat out/locust_cpu.json)"
