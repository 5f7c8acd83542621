"""CLI commands of the network issue: datagen, train, model info, model eval, bench network."""

import json
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from screwgrasp.cli import app

runner = CliRunner()
SAMPLE = Path(__file__).resolve().parents[1] / "data" / "datagen"


def test_datagen_json_summary_and_resume(tmp_path):
    args = ["datagen", "--family", "v1", "--out", str(tmp_path), "--cuboids", "2", "--draws", "1", "--workers", "1"]
    first = runner.invoke(app, [*args, "--json"])
    assert first.exit_code == 0, first.output
    body = json.loads(first.stdout)
    for key in ("points", "cuboids", "infeasible_fraction", "wall_s", "solves_per_s"):
        assert key in body
    assert body["generated"] == 2 and body["points"] > 1000
    again = json.loads(runner.invoke(app, [*args, "--json"]).stdout)
    assert again["generated"] == 0 and again["skipped"] == 2 and again["points"] == body["points"]


def test_datagen_bad_family(tmp_path):
    result = runner.invoke(app, ["datagen", "--family", "v7", "--out", str(tmp_path), "--json"])
    assert result.exit_code == 2
    assert json.loads(result.stdout)["error"]["field"] == "family"


def test_train_json(tmp_path):
    args = ["train", "--data", str(SAMPLE / "v1"), "--out", str(tmp_path / "m"), "--epochs", "2", "--width", "8"]
    result = runner.invoke(app, [*args, "--json"])
    assert result.exit_code == 0, result.output
    card = json.loads(result.stdout)
    assert card["epochs"] == 2 and "curve" not in card
    assert (tmp_path / "m" / "loss_curve.png").is_file()


def test_model_info_json():
    result = runner.invoke(app, ["model", "info", "--json"])
    assert result.exit_code == 0, result.output
    body = json.loads(result.stdout)
    assert body["default"] == "v2"
    assert {"v1", "v2", "v3"} <= set(body["models"])
    assert all(len(body["models"][name]["sha256"]) == 64 for name in ("v1", "v2", "v3"))


def test_model_eval_json_small():
    args = ["model", "eval", "--family", "v2", "--cuboids", "1", "--draws", "1", "--workers", "1", "--seed", "99"]
    result = runner.invoke(app, [*args, "--json"])
    assert result.exit_code == 0, result.output
    body = json.loads(result.stdout)
    assert set(body["models"]) >= {"v1", "v2"}
    # Against the SOCP's labels of a fresh cuboid (8 screws of every family): the network trained
    # on every family ranks them (0.85 when written) and its top 10 holds the optimum; the one
    # trained on pivots alone does not (-0.13; DESIGN.md section 5: it only ever saw one l).
    v1, v2 = body["models"]["v1"], body["models"]["v2"]
    assert body["groups"] == v2["groups"] == 8
    assert v2["spearman_median"] >= 0.75 and v2["top10_fraction_median"] == pytest.approx(1.0)
    assert v1["spearman_median"] < v2["spearman_median"] - 0.5


def test_bench_network_json():
    start = time.perf_counter()
    result = runner.invoke(app, ["bench", "network", "--pairs", "100", "--repeats", "10", "--json"])
    elapsed_ms = (time.perf_counter() - start) * 1e3
    assert result.exit_code == 0, result.output
    body = json.loads(result.stdout)
    assert body["pairs"] == 100 and body["repeats"] == 10
    # Milliseconds, from both sides: half the timed calls take at least the median, all within
    # the command's wall time; and one call's 100 x 59,008 flops (12x64 + 7 x 64x64 + 64
    # multiply-adds a pair) cannot run faster than 256 Gflop/s a thread (4 GHz, two 16-lane FMAs).
    assert body["repeats"] / 2 * body["median_ms"] <= elapsed_ms
    flops = 100 * 2 * (12 * 64 + 7 * 64 * 64 + 64)
    assert body["median_ms"] * 1e-3 >= flops / (body["threads"] * 256e9)


@pytest.mark.parametrize(
    "command", [["datagen"], ["train"], ["model"], ["model", "info"], ["model", "eval"], ["bench", "network"]]
)
def test_help(command):
    result = runner.invoke(app, [*command, "--help"])
    assert result.exit_code == 0
