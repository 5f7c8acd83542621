#!/usr/bin/env bash
# Generate the gRPC Python code from proto/ (run by scripts/install.sh; never edit the output).
#   scripts/gen_proto.sh [PYTHON] [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
python="${1:-.venv/bin/python}"
out="${2:-service/grpc/gen}"
mkdir -p "$out"
"$python" -m grpc_tools.protoc -Iproto --python_out="$out" --grpc_python_out="$out" --pyi_out="$out" \
  proto/screwgrasp/v1/planner.proto
# Make the generated tree a package and its imports relative to it.
find "$out" -type d -exec sh -c 'touch "$0/__init__.py"' {} \;
sed -i 's/^from screwgrasp\.v1 import planner_pb2/from . import planner_pb2/' "$out/screwgrasp/v1/planner_pb2_grpc.py"
# The one body <-> message codec travels with the generated code (the client's setup.py does the same).
cp proto/screwgrasp/v1/wire_codec.py "$out/screwgrasp/v1/wire_codec.py"
echo "gen_proto: $out/screwgrasp/v1/planner_pb2{,_grpc}.py"
