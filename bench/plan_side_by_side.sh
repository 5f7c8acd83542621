#!/usr/bin/env bash
# The planner's latency, this checkout against an earlier commit, in alternating rounds.
#   bench/plan_side_by_side.sh REV [ROUNDS] [POINTS]
# This machine's speed drifts by tens of percent over minutes, so only runs side by side compare:
# REV is checked out in a git worktree (/tmp/screwgrasp-base-REV, kept for reuse) and served by this
# checkout's venv with PYTHONPATH; each round runs `screwgrasp bench plan` (100 runs, 1 mm noise,
# 2 % strays, torch and BLAS on one thread) there, here, here again and there again (ABBA: a drift
# within the round falls on both alike). Prints per tree the median and best of its p50s and each
# stage's median over the runs, then here / base per stage: a stage neither tree changed shows what
# the machine's drift alone did between the trees' runs.
set -euo pipefail
cd "$(dirname "$0")/.."
rev="${1:?usage: bench/plan_side_by_side.sh REV [ROUNDS] [POINTS]}"; rounds="${2:-5}"; points="${3:-20000}"
here=$(pwd)
base="/tmp/screwgrasp-base-$(git rev-parse --short "$rev")"
[ -d "$base" ] || git worktree add -q --detach "$base" "$rev"
bench() {  # $1: tree
  (cd "$1" && OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 PYTHONPATH="$1" "$here/.venv/bin/python" -m screwgrasp \
    bench plan --points "$points" --noise 0.001 --outliers 0.02 --runs 100 --json 2>/dev/null)
}
for _ in $(seq "$rounds"); do
  echo "base $(bench "$base")"
  echo "here $(bench "$here")"
  echo "here $(bench "$here")"
  echo "base $(bench "$base")"
done | .venv/bin/python -c '
import json, statistics, sys
runs = {}
for line in sys.stdin:
    tree, payload = line.split(" ", 1)
    runs.setdefault(tree, []).append(json.loads(payload))
medians = {}
for tree, rows in runs.items():
    p50 = [r["p50_ms"] for r in rows]
    medians[tree] = {k: statistics.median(r["stages_ms"][k] for r in rows) for k in rows[0]["stages_ms"]}
    medians[tree]["p50"] = statistics.median(p50)
    stages = " ".join(f"{k}={v:.2f}" for k, v in medians[tree].items() if k != "p50")
    print(f"{tree}: p50 median {statistics.median(p50):.2f} ms, best {min(p50):.2f} ms ({len(p50)} runs); stage medians: {stages}")
if {"base", "here"} <= medians.keys():
    here, base = medians["here"], medians["base"]
    ratios = " ".join(f"{k}={here[k] / base[k]:.2f}" for k in base if base[k] > 0.01)
    print(f"here / base: {ratios}")
'
