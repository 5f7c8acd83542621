"""The screwgrasp CLI, run in-process through typer's runner and once as a real console script."""

import json
import subprocess
import sys
import time

import pytest
from typer.testing import CliRunner

from screwgrasp.cli import app
from screwmetric.geometry.cloud_io import load_cloud
from screwmetric.geometry.obb import gravity_aligned_box

runner = CliRunner()

CENTRE_GRASP = {"c1": [0, -0.03, 0], "n1": [0, 1, 0], "c2": [0, 0.03, 0], "n2": [0, -1, 0], "l": [1, 0, 0]}


def write(tmp_path, payload):
    path = tmp_path / "request.json"
    path.write_text(json.dumps(payload))
    return path


@pytest.mark.parametrize("solver", ["fast", "reference"])
def test_metric_json_worked_example(tmp_path, solver):
    result = runner.invoke(
        app, ["metric", "--request", str(write(tmp_path, {**CENTRE_GRASP, "solver": solver})), "--json"]
    )
    assert result.exit_code == 0, result.output
    body = json.loads(result.stdout)
    assert set(body) == {"eta", "status", "forces"}
    assert body["status"] == "optimal"
    assert body["eta"] == pytest.approx(0.03 * (18 - 4.905), abs=1e-6)
    assert len(body["forces"]["fingers"]) == 2 and body["forces"]["env"] == []


def test_metric_with_env_and_parameters(tmp_path):
    payload = {
        "c1": [-0.04, -0.03, 0.09],
        "n1": [0, 1, 0],
        "c2": [-0.04, 0.03, 0.09],
        "n2": [0, -1, 0],
        "l": [0, 1, 0],
        "env": [
            {"point": [0.05, -0.03, -0.1], "normal": [0, 0, 1]},
            {"point": [0.05, 0.03, -0.1], "normal": [0, 0, 1]},
        ],
        "mu": 0.3,
        "mu_env": 0.4,
        "e_r": 0.01,
        "f_max": 30,
        "mass": 0.5,
        "gravity": [0, 0, -9.81],
        "com": [0, 0, 0],
    }
    result = runner.invoke(app, ["metric", "-r", str(write(tmp_path, payload)), "--json"])
    body = json.loads(result.stdout)
    assert body["status"] == "optimal"
    assert len(body["forces"]["env"]) == 2
    assert body["eta"] == pytest.approx(0.36939, abs=1e-4)


def test_metric_infeasible_reports_null_eta(tmp_path):
    payload = {**CENTRE_GRASP, "c1": [0.06, -0.03, 0], "c2": [0.06, 0.03, 0]}
    result = runner.invoke(app, ["metric", "-r", str(write(tmp_path, payload)), "--json"])
    assert result.exit_code == 0
    assert json.loads(result.stdout) == {"eta": None, "status": "infeasible", "forces": None}


@pytest.mark.parametrize(
    ("change", "code", "field"),
    [
        ({"l": [0, 0, 2]}, "invalid_screw", "l"),
        ({"n1": [0, 0.5, 0]}, "invalid_input", "normals"),
        ({"mu": -1}, "invalid_input", "mu"),
        ({"bogus": 1}, "invalid_input", "bogus"),
        ({"c1": [0, 0]}, "invalid_input", "c1"),
    ],
)
def test_metric_bad_input_gives_error_body_and_exit_2(tmp_path, change, code, field):
    result = runner.invoke(app, ["metric", "-r", str(write(tmp_path, {**CENTRE_GRASP, **change})), "--json"])
    assert result.exit_code == 2
    error = json.loads(result.stdout)["error"]
    assert error["code"] == code
    assert error["field"] == field
    assert error["message"]


def test_metric_missing_file(tmp_path):
    result = runner.invoke(app, ["metric", "-r", str(tmp_path / "nope.json")])
    assert result.exit_code == 2
    assert "cannot read" in result.stderr


def test_metric_human_output(tmp_path):
    result = runner.invoke(app, ["metric", "-r", str(write(tmp_path, CENTRE_GRASP))])
    assert result.exit_code == 0
    assert "eta:    0.392850 N m" in result.stdout


def test_bench_socp_json_small():
    start = time.perf_counter()
    result = runner.invoke(app, ["bench", "socp", "--n", "12", "--json"])
    elapsed_ms = (time.perf_counter() - start) * 1e3
    assert result.exit_code == 0, result.output
    body = json.loads(result.stdout)
    for key in ("n", "fast_median_ms", "reference_median_ms", "speedup", "max_abs_diff"):
        assert key in body
    assert body["n"] == 12
    assert body["max_abs_diff"] <= 1e-6
    assert body["status_mismatches"] == 0
    # Milliseconds: each path times its own pass over the 12 instances, so half of each pass's
    # solves take at least its median, all within the command's wall time.
    assert 12 / 2 * (body["fast_median_ms"] + body["reference_median_ms"]) <= elapsed_ms
    assert body["speedup"] > 1  # the direct conic build skips cvxpy's canonicalisation


def test_cloud_info_json(real_clouds_dir):
    result = runner.invoke(app, ["cloud", "info", str(real_clouds_dir / "cheezit_cracker_box.ply"), "--json"])
    assert result.exit_code == 0, result.output
    body = json.loads(result.stdout)
    assert body["points"] == 2436
    # what it prints is the library's min/max box of that file (whose own oracle is in test_obb)
    box = gravity_aligned_box(load_cloud(real_clouds_dir / "cheezit_cracker_box.ply").points)
    assert body["bounding_box"]["extents"] == pytest.approx(box.extents.tolist(), abs=1e-12)
    assert len(body["bounding_box"]["vertices"]) == 8


def test_cloud_info_bad_file(tmp_path):
    result = runner.invoke(app, ["cloud", "info", str(tmp_path / "x.ply"), "--json"])
    assert result.exit_code == 2
    assert json.loads(result.stdout)["error"]["code"] == "unreadable_cloud"


def test_cloud_convert(tmp_path, real_clouds_dir):
    out = tmp_path / "domino.npy"
    result = runner.invoke(app, ["cloud", "convert", str(real_clouds_dir / "domino_sugar_box.ply"), str(out), "--json"])
    assert result.exit_code == 0
    assert json.loads(result.stdout)["points"] == 1209
    assert out.is_file()


@pytest.mark.parametrize(
    "command",
    [
        [],
        ["metric"],
        ["demo"],
        ["bench"],
        ["bench", "socp"],
        ["bench", "fge"],
        ["cloud"],
        ["cloud", "info"],
        ["cloud", "convert"],
        ["fge", "run"],
        ["fge", "report"],
        ["sim", "run"],
    ],
)
def test_every_command_has_help(command):
    result = runner.invoke(app, [*command, "--help"])
    assert result.exit_code == 0
    assert "Usage" in result.stdout


def test_console_script_runs_as_a_module(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "screwgrasp", "metric", "-r", str(write(tmp_path, CENTRE_GRASP)), "--json"],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["status"] == "optimal"
