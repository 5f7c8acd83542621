"""CLI commands of the network issue: datagen, train, model info, model eval, bench network."""

import json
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
    assert {"v1", "v2"} <= set(body["models"])
    assert len(body["models"]["v2"]["sha256"]) == 64


def test_model_eval_json_small():
    args = ["model", "eval", "--family", "v2", "--cuboids", "1", "--draws", "1", "--workers", "1", "--seed", "99"]
    result = runner.invoke(app, [*args, "--json"])
    assert result.exit_code == 0, result.output
    body = json.loads(result.stdout)
    assert set(body["models"]) >= {"v1", "v2"}
    for scores in body["models"].values():
        assert -1.0 <= scores["spearman_median"] <= 1.0
        assert 0.0 <= scores["top10_fraction_median"] <= 1.0


def test_bench_network_json():
    result = runner.invoke(app, ["bench", "network", "--pairs", "100", "--repeats", "10", "--json"])
    assert result.exit_code == 0, result.output
    body = json.loads(result.stdout)
    assert body["pairs"] == 100 and body["median_ms"] > 0


@pytest.mark.parametrize(
    "command", [["datagen"], ["train"], ["model"], ["model", "info"], ["model", "eval"], ["bench", "network"]]
)
def test_help(command):
    result = runner.invoke(app, [*command, "--help"])
    assert result.exit_code == 0
