#!/usr/bin/env bash
# Install the client alone into a fresh venv and prove it brings no torch, open3d, pybullet or
# cvxpy; print its installed size.   scripts/check_client_install.sh [VENV_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${1:-/tmp/screwgrasp-client-venv}"
python="${PYTHON:-python3.11}"
command -v "$python" >/dev/null 2>&1 || python=python3
rm -rf "$venv"
"$python" -m venv "$venv"
"$venv/bin/python" -m pip install -q --disable-pip-version-check './client[grpc]'
(cd /tmp && "$venv/bin/python" - <<'PY'
import importlib.util
import sys

heavy = [m for m in ("torch", "open3d", "pybullet", "cvxpy", "clarabel", "fastapi", "service", "models") if importlib.util.find_spec(m)]
if heavy:
    sys.exit(f"client venv has server packages: {heavy}")
import screwgrasp_client
from screwgrasp_client import GraspClient, GrpcGraspClient  # noqa: F401  (the gRPC stubs were generated at build)
print("client-check: imports ok, no torch/open3d/pybullet/cvxpy")
PY
)
site=$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
echo "client-check: site-packages $(du -sh "$site" | cut -f1) (with pip $(du -sh "$site/pip" | cut -f1)); screwgrasp_client $(du -sh "$site/screwgrasp_client" | cut -f1)"
