"""screwgrasp fge run and fge report from the command line (JSON outputs)."""

import json

from typer.testing import CliRunner

from screwgrasp.cli import app
from tests.service.worker.conftest import make_trials

runner = CliRunner()


def test_fge_run_then_report(tmp_path):
    trials, out = tmp_path / "trials", tmp_path / "out"
    trials.mkdir()
    make_trials(trials, n=3, points=800)
    result = runner.invoke(app, ["fge", "run", str(trials), "--out", str(out), "--workers", "1", "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert summary["evaluated"] == 3 and summary["failed"] == 0 and summary["fge_median"] is not None

    report = runner.invoke(app, ["fge", "report", str(out), "--json"])
    assert report.exit_code == 0, report.output
    body = json.loads(report.stdout)
    assert body["overall"]["trials"] == 3 and body["histogram"].endswith("fge_histogram.png")
    assert {t["task"] for t in body["tasks"]} == {"pivot", "random"}
    assert (out / "report.md").exists()


def test_fge_run_errors_are_reported(tmp_path):
    result = runner.invoke(app, ["fge", "run", str(tmp_path / "none"), "--out", str(tmp_path / "o"), "--json"])
    assert result.exit_code == 2
    assert json.loads(result.stdout)["error"]["field"] == "trials"
    report = runner.invoke(app, ["fge", "report", str(tmp_path), "--json"])
    assert report.exit_code == 2 and json.loads(report.stdout)["error"]["code"] == "invalid_input"
