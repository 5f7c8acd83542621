#!/usr/bin/env bash
# Create .venv (when missing) and install screwgrasp with every dependency pinned.
#
#   scripts/install.sh [VENV_DIR]
#
# - apt-gets libusb-1.0-0 when the system lacks it (open3d's import needs it; root or sudo);
# - installs torch==2.13.0 first (the CPU wheel; any other pin pulls a multi-GB CUDA build);
# - installs open3d-cpu (open3d's API without the 600 MB of GPU code);
# - installs the project in editable mode with the dev tools, every package pinned by
#   constraints.txt, so a fresh install is the tested one;
# - generates the gRPC code from proto/ (never committed, never hand-edited).
set -euo pipefail

cd "$(dirname "$0")/.."
venv="${1:-.venv}"
python="${PYTHON:-python3.11}"
command -v "$python" >/dev/null 2>&1 || python=python3

if ! ldconfig -p 2>/dev/null | grep -q 'libusb-1\.0\.so\.0'; then
  echo "install: libusb-1.0-0 missing (open3d needs it); installing it with apt-get" >&2
  sudo_cmd=""
  [ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq libusb-1.0-0 >/dev/null
fi

if [ ! -x "$venv/bin/python" ]; then
  echo "install: creating $venv with $("$python" --version)" >&2
  "$python" -m venv "$venv"
fi
pip=("$venv/bin/python" -m pip --disable-pip-version-check)
"${pip[@]}" install -q --upgrade pip wheel "setuptools>=77"
"${pip[@]}" install -q -c constraints.txt torch==2.13.0 open3d-cpu
"${pip[@]}" install -q -c constraints.txt -e '.[dev]'
"${pip[@]}" install -q -c constraints.txt -e './client[grpc]'
scripts/gen_proto.sh "$venv/bin/python" service/grpc/gen
"$venv/bin/python" -c "import torch, open3d, cvxpy, clarabel, pybullet; print('install: ok, torch', torch.__version__, '| open3d', open3d.__version__)"
