"""The import layers of the product card: geometry/metric <- models <- service <- CLI; the client
imports nothing of the server; and no module grows past the size a reader takes in."""

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("screwmetric", "models", "service", "sim_harness", "screwgrasp")
#: The client's package (installed on its own): it may import none of the packages above.
CLIENT = REPO / "client" / "screwgrasp_client"
#: Generated code, left out of the size rule (scripts/gen_proto.sh and client/setup.py write it).
GENERATED = ("service/grpc/gen", "client/screwgrasp_client/_gen")
#: The most lines a hand-written module may have (issue #11).
MAX_MODULE_LINES = 400
# What each top-level package may import from the others.
ALLOWED = {
    "screwmetric": set(),
    "models": {"screwmetric"},
    "service": {"screwmetric", "models"},
    "sim_harness": {"screwmetric", "screwgrasp_client"},
    "screwgrasp": {"screwmetric", "models", "service", "sim_harness"},
}


def imported_packages(package: str, root: Path | None = None) -> set[str]:
    found = set()
    for path in (root or REPO / package).rglob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            found.update(name.split(".")[0] for name in names)
    return found & (set(PACKAGES) - {package})


def test_each_package_imports_only_the_layers_below():
    for package in PACKAGES:
        extra = imported_packages(package) - ALLOWED[package]
        assert not extra, f"{package} imports {sorted(extra)}"


def test_core_imports_no_heavy_frameworks():
    banned = {"torch", "fastapi", "grpc", "pybullet", "dask", "rerun"}
    for path in (REPO / "screwmetric").rglob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import | ast.ImportFrom):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                assert not {n.split(".")[0] for n in names} & banned, path


def test_the_client_imports_nothing_of_the_server():
    assert not imported_packages("screwgrasp_client", CLIENT) & set(PACKAGES)


def test_no_module_is_over_400_lines():
    roots = [REPO / p for p in PACKAGES] + [CLIENT, REPO / "bench", REPO / "proto"]
    long = {}
    for root in roots:
        for path in root.rglob("*.py"):
            rel = path.relative_to(REPO).as_posix()
            if rel.startswith(GENERATED):
                continue
            lines = len(path.read_text().splitlines())
            if lines > MAX_MODULE_LINES:
                long[rel] = lines
    assert not long, f"modules over {MAX_MODULE_LINES} lines: {long}"
