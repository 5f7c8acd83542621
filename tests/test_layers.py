"""The import layers of the product card: geometry/metric <- models <- service <- CLI; no cycles."""

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("screwmetric", "models", "service", "sim_harness", "screwgrasp")
# What each top-level package may import from the others.
ALLOWED = {
    "screwmetric": set(),
    "models": {"screwmetric"},
    "service": {"screwmetric", "models"},
    "sim_harness": {"screwmetric", "screwgrasp_client"},
    "screwgrasp": {"screwmetric", "models", "service", "sim_harness"},
}


def imported_packages(package: str) -> set[str]:
    found = set()
    for path in (REPO / package).rglob("*.py"):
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
