"""Build hook: generate the gRPC stubs from ../proto into screwgrasp_client/_gen (never committed)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent
PROTO_ROOT = HERE.parent / "proto"
OUT = HERE / "screwgrasp_client" / "_gen"


def generate() -> None:
    """Run grpc_tools.protoc on proto/screwgrasp/v1/planner.proto (a build requirement)."""
    proto = PROTO_ROOT / "screwgrasp" / "v1" / "planner.proto"
    if not proto.is_file():
        if (OUT / "screwgrasp" / "v1" / "planner_pb2.py").is_file():
            return  # building from an sdist that already carries the generated code
        raise SystemExit(f"cannot find {proto}: build the client from the screwgrasp repository")
    (OUT / "screwgrasp" / "v1").mkdir(parents=True, exist_ok=True)
    subprocess.run(
        [
            sys.executable,
            "-m",
            "grpc_tools.protoc",
            f"-I{PROTO_ROOT}",
            f"--python_out={OUT}",
            f"--grpc_python_out={OUT}",
            f"--pyi_out={OUT}",
            str(proto),
        ],
        check=True,
    )
    for folder in (OUT, OUT / "screwgrasp", OUT / "screwgrasp" / "v1"):
        (folder / "__init__.py").touch()
    stub = OUT / "screwgrasp" / "v1" / "planner_pb2_grpc.py"
    stub.write_text(stub.read_text().replace("from screwgrasp.v1 import planner_pb2", "from . import planner_pb2"))
    # the one body <-> message codec, shared with the service (proto/screwgrasp/v1/wire_codec.py)
    codec = PROTO_ROOT / "screwgrasp" / "v1" / "wire_codec.py"
    (OUT / "screwgrasp" / "v1" / "wire_codec.py").write_text(codec.read_text())


class BuildWithProto(build_py):
    """build_py that (re)generates the stubs first."""

    def run(self) -> None:
        """Generate, then build as usual."""
        generate()
        super().run()


generate()  # before setup(): the package list names the generated packages
setup(cmdclass={"build_py": BuildWithProto})
