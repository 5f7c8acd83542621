"""``screwgrasp fge report``: medians, fractions at 0.9, groups, baselines, the histogram."""

import json

import orjson
import pytest

from screwmetric.errors import InvalidInputError
from service.worker.batch import results_path
from service.worker.report import build_report


def _row(tid, obj, task, fge, at1, rnd=(0.5, 0.4), ctr=(0.3, 0.2), success=None):
    result = {
        "fge": fge,
        "fge_at_1": at1,
        "k": 10,
        "m": 100,
        "occupied_cells": 50,
        "infeasible_cells": 0,
        "eta_best_network": 1.0,
        "eta_best_socp": 1.0,
        "baselines": {"random": {"fge": rnd[0], "fge_at_1": rnd[1]}, "centre": {"fge": ctr[0], "fge_at_1": ctr[1]}},
    }
    meta = {} if success is None else {"success": success}
    return {"trial_id": tid, "object": obj, "task": task, "status": "ok", "result": result, "meta": meta}


@pytest.fixture()
def out(tmp_path):
    rows = [
        _row("a", "box", "pivot", 1.0, 0.95, success=True),
        _row("b", "box", "pivot", 0.8, 0.7, success=False),
        _row("c", "can", "pour", 0.95, 0.92, success=True),
        _row("d", "can", "pour", None, None),  # every pair infeasible
        {"trial_id": "e", "object": "can", "task": "pour", "status": "error", "result": None, "error": {}},
    ]
    results_path(tmp_path).write_bytes(b"".join(orjson.dumps(r) + b"\n" for r in rows))
    return tmp_path


def test_report_numbers(out):
    report = build_report(out)
    o = report.overall
    assert (o.trials, o.scored, o.no_fge, o.failed) == (5, 3, 1, 1)
    net = o.scores["network"]
    assert net["fge"].median == pytest.approx(0.95)
    assert net["fge"].fraction_ge_0_9 == pytest.approx(2 / 3)
    assert net["fge_at_1"].median == pytest.approx(0.92)
    assert o.scores["random"]["fge"].median == pytest.approx(0.5)
    assert o.scores["centre"]["fge_at_1"].mean == pytest.approx(0.2)
    assert o.success_rate == pytest.approx(2 / 3)
    groups = {(g.object, g.task): g for g in report.groups}
    assert groups[("box", "pivot")].scores["network"]["fge"].median == pytest.approx(0.9)
    assert groups[("can", "pour")].failed == 1
    assert [t.task for t in report.tasks] == ["pivot", "pour"]


def test_report_files(out):
    build_report(out)
    assert (out / "fge_histogram.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    doc = json.loads((out / "report.json").read_text())
    assert doc["overall"]["scored"] == 3
    md = (out / "report.md").read_text()
    assert "| box | pivot | 2 | 2 | 0.900 |" in md and "fge_histogram.png" in md


def test_no_results(tmp_path):
    with pytest.raises(InvalidInputError, match="fge run"):
        build_report(tmp_path)


def test_report_groups_by_object_and_by_size_class(tmp_path):
    """A domino-thin box, a short one and a regular one fall in their classes (hand-sorted sizes)."""
    from service.worker.report import size_class

    assert size_class((0.089, 0.0127, 0.175)) == "jaw < 20 mm"  # the domino box
    assert size_class((0.10, 0.05, 0.026)) == "a side < 40 mm"  # 26 mm tall
    assert size_class((0.16, 0.06, 0.21)) == "regular"
    assert size_class(None) == "unknown"
    rows = [
        _row("a", "domino", "random", 1.0, 1.0),
        _row("b", "domino", "pivot", 1.0, 0.5),
        _row("c", "cracker", "random", 1.0, 0.95),
    ]
    rows[0]["result"] |= {"box_extents": [0.089, 0.0127, 0.175], "scorer": "socp"}
    rows[1]["result"] |= {"box_extents": [0.089, 0.0127, 0.175], "scorer": "socp"}
    rows[2]["result"] |= {"box_extents": [0.16, 0.06, 0.21], "scorer": "network"}
    results_path(tmp_path).write_bytes(b"".join(orjson.dumps(r) + b"\n" for r in rows))
    report = build_report(tmp_path, plot=False)
    objects = {g.object: g for g in report.objects}
    assert objects["domino"].trials == 2 and objects["domino"].task == "all"
    assert objects["domino"].scores["network"]["fge_at_1"].fraction_ge_0_9 == pytest.approx(0.5)
    classes = {g.object: g.trials for g in report.size_classes}
    assert classes == {"jaw < 20 mm": 2, "regular": 1, "scorer: network": 1, "scorer: socp": 2}
    assert "## By size class of the box, and by scorer" in (tmp_path / "report.md").read_text()
