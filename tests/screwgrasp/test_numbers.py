"""make numbers: README.md's figures are what docs/numbers.json says, and the registry reads outputs right."""

import json
import re
import sys
from pathlib import Path

import pytest

from screwgrasp.numbers.entries import REGISTRY, by_name
from screwgrasp.numbers.measurement import (
    CommandRun,
    Measurement,
    argv,
    read_json,
    read_junit,
    read_locust_csv,
    read_study,
)
from screwgrasp.numbers.readme import REGIONS, regions, render
from screwgrasp.numbers.runner import run_all

REPO = Path(__file__).resolve().parents[2]
README = REPO / "README.md"
NUMBERS = REPO / "docs" / "numbers.json"
CODE = re.compile(r"`([^`]+)`")


def committed():
    return README.read_text(), json.loads(NUMBERS.read_text())


def table_rows(body):
    """The data rows of the measured region's table, as lists of cells."""
    lines = [line for line in body.splitlines() if line.startswith("| ")]
    assert lines[0].startswith("| what | command | result |") and lines[1].startswith("| ---")
    return [re.split(r"(?<!\\) \| ", line.strip("| ")) for line in lines[2:]]


def test_readme_regions_are_what_render_makes_of_the_committed_numbers():
    text, doc = committed()
    rendered = render(text, doc)
    stale = [name for name, body in regions(rendered).items() if regions(text)[name] != body]
    assert not stale, f"README regions {stale} differ from docs/numbers.json: run `screwgrasp numbers render`"
    assert rendered == text
    assert set(regions(text)) == set(REGIONS), "every kind of region appears in README.md once"


def test_a_hand_edited_figure_is_caught():
    text, doc = committed()
    body = regions(text)["measured"]
    first_digit = re.search(r"\d", table_rows(body)[0][2])
    assert first_digit is not None
    digit = first_digit.group()
    edited_row = table_rows(body)[0][2].replace(digit, str((int(digit) + 1) % 10), 1)
    edited = text.replace(table_rows(body)[0][2], edited_row, 1)
    assert edited != text
    assert render(edited, doc) == text  # render puts the measured figure back


def test_every_command_shown_is_one_the_registry_runs():
    text, doc = committed()
    rows = table_rows(regions(text)["measured"])
    shown = [c for row in rows for c in CODE.findall(row[1])]
    registry = {c for m in REGISTRY for c in m.commands}
    assert shown and set(shown) <= registry, set(shown) - registry
    assert set(shown) == {c for m in REGISTRY if m.row for c in m.commands}, "a table measurement is not shown"
    for m in REGISTRY:
        ran = [run["command"] for run in doc["measurements"][m.name]["runs"]]
        assert ran == list(m.commands), f"{m.name}: numbers.json ran {ran}, the registry runs {m.commands}"


def test_numbers_json_says_where_and_when():
    _, doc = committed()
    for name, entry in doc["measurements"].items():
        assert re.fullmatch(r"[0-9a-f]{40}", entry["commit"]), name
        assert re.match(r"\d{4}-\d\d-\d\dT", entry["date"]), name
        assert {"cpu", "cores", "memory_gib", "python", "torch"} <= set(entry["machine"]), name
    assert "shared 2-core machine" in doc["note"] and "medians" in doc["note"]


# A hand-written `sim run --json` output: 400 scored trials. Fractions chosen so that the counts
# are exact (0.815 * 400 = 326, 0.7925 * 400 = 317) and the medians are plain numbers.
STUDY = {
    "summary": {
        "trials": 400,
        "executed": 0,
        "by_task": {"random": {"trials": 400, "executed": 0, "plan_errors": 2}},
        "by_object": {"cracker_box/random": {"trials": 10}},
        "records": [{"trial_id": "cracker_box-random-0-00"}],
        "wall_s": 41.0,
    },
    "fge": {"trials": 400},
    "report": {
        "overall": {
            "trials": 400,
            "scored": 400,
            "no_fge": 0,
            "failed": 0,
            "scores": {
                "network": {
                    "fge": {"median": 1.0, "fraction_ge_0_9": 0.7925},
                    "fge_at_1": {"median": 0.9, "fraction_ge_0_9": 0.5},
                },
                "random": {
                    "fge": {"median": 0.94, "fraction_ge_0_9": 0.815},
                    "fge_at_1": {"median": 0.5, "fraction_ge_0_9": 0.0},
                },
                "centre": {
                    "fge": {"median": 0.91, "fraction_ge_0_9": 0.52},
                    "fge_at_1": {"median": 0.7, "fraction_ge_0_9": 0.25},
                },
            },
        },
        "groups": [{"object": "cracker_box"}],
        "tasks": [],
    },
    "wall_s": 44.0,
}


def test_the_400_trial_row_from_a_hand_written_output():
    stdout = "pybullet build time: Jan 29 2025 23:17:20\nEGL device choice: -1 of 1.\n" + json.dumps(STUDY) + "\n"
    raw = read_study(stdout, REPO)
    assert "records" not in raw["summary"] and "by_object" not in raw["summary"] and "groups" not in raw["report"]
    assert raw["report"]["overall"] == STUDY["report"]["overall"]
    served = [
        {"object": o, "scores": {"network": {"fge_at_1": {"fraction_ge_0_9": f}}}} for o, f in (("a", 0.9), ("b", 0.5))
    ]
    second = {**raw, "report": {**raw["report"], "objects": served}}
    text = by_name(["study-400"])[0].result(
        [CommandRun("screwgrasp sim run …", 47.6, raw), CommandRun("screwgrasp sim run … --seed 1", 50.0, second)]
    )
    assert text.startswith("FGE@1 median 0.900, FGE@1 ≥ 0.9 on 50.0 % (random ranking 0.500 / 0.0 %, ")
    assert "centre grasp 0.700 / 25.0 %)" in text
    assert "FGE ≥ 0.9 on 317 of 400, but a random ranking's median is 0.94" in text
    assert "reaches FGE ≥ 0.9 on 326 of 400 (81.5 %; centre grasp 0.91 / 52.0 %;" in text
    assert "2 of 400 refused, 0 without FGE; 48 s; seed 0: FGE@1 ≥ 0.9 on 50.0 %, 0 of 0 objects" in text
    assert text.endswith("seed 1: FGE@1 ≥ 0.9 on 50.0 %, 1 of 2 objects on ≥ 80 % of their trials")  # a 0.9, b 0.5


def test_read_json_refuses_an_output_without_a_document():
    with pytest.raises(ValueError, match="no JSON"):
        read_json("pybullet build time: today\n", REPO)


def test_the_load_row_from_a_hand_written_locust_csv(tmp_path):
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "locust_stats.csv").write_text(
        "Type,Name,Request Count,Failure Count,Median Response Time,Requests/s,50%,99%\n"
        "POST,/v1/plan (binary),4910,0,150,86.8,150,350\n"
        ",Aggregated,4910,0,150,86.8,150,350\n"
    )
    raw = read_locust_csv("out/locust_stats.csv")("locust summary table", tmp_path)
    assert raw["Request Count"] == 4910 and raw["Name"] == "Aggregated"
    text = by_name(["load"])[0].result([CommandRun("bench/load_test.sh 16 60 2", 75.0, raw)])
    assert text == "4,910 plans, 0 errors, 86.8 req/s, p50 150 ms, p99 350 ms"


def test_the_test_count_from_a_hand_written_junit_file(tmp_path):
    (tmp_path / "tests.xml").write_text(
        '<?xml version="1.0"?><testsuites><testsuite name="pytest" tests="4" failures="1" errors="0" '
        'skipped="1" time="9.5"><testcase classname="a" name="t1" time="1.0"/>'
        '<testcase classname="a" name="t2" time="7.25"><failure message="x"/></testcase>'
        '<testcase classname="b" name="t3" time="0.5"><skipped/></testcase>'
        '<testcase classname="b" name="t4" time="0.75"/></testsuite></testsuites>'
    )
    raw = read_junit("tests.xml")("", tmp_path)
    assert raw["passed"] == 2 and raw["failing"] == ["a::t2"]
    assert raw["slowest"] == "a::t2" and raw["slowest_s"] == 7.25
    text = by_name(["tests"])[0].result([CommandRun("pytest", 12.4, raw)])
    assert text == "3 tests in about 12 s (1 of them failing in the working tree measured)"


def _doc(**runs):
    entry = {"commit": "0" * 40, "dirty": False, "date": "2026-12-15T00:00:00+00:00", "files": {}}
    entry["machine"] = {"cpu": "CPU", "cores": 2, "memory_gib": 8.0, "python": "3.11", "torch": "2"}
    return {"measurements": {name: {**entry, "runs": [r.to_dict() for r in rs]} for name, rs in runs.items()}}


def test_render_rewrites_only_the_regions():
    plan = CommandRun("screwgrasp bench plan", 5.0, {"p50_ms": 7.25})
    demo = CommandRun("screwgrasp demo", 63.6, {})
    text = (
        "Prose 1.5 s stays.\nPlanned: <!-- numbers:status-plan -->old<!-- /numbers --> (see below).\n"
        "Demo <!-- numbers:demo -->99 s<!-- /numbers -->, 2 cores.\n"
    )
    out = render(text, _doc(plan=[plan], demo=[demo]))
    assert out == (
        "Prose 1.5 s stays.\nPlanned: <!-- numbers:status-plan -->plan latency 7.2 ms, within the 8 ms asked"
        "<!-- /numbers --> (see below).\nDemo <!-- numbers:demo -->64 s<!-- /numbers -->, 2 cores.\n"
    )
    with pytest.raises(ValueError, match="unpaired"):
        render(text + "<!-- numbers:demo -->", _doc(plan=[plan], demo=[demo]))
    with pytest.raises(ValueError, match="unknown"):
        render("<!-- numbers:nonsense -->x<!-- /numbers -->", _doc())
    with pytest.raises(KeyError, match="--only demo"):
        render("<!-- numbers:demo -->x<!-- /numbers -->", _doc())


def _fake(name, code, *, fresh=()):
    command = f".venv/bin/python -c \"import json, sys; print(json.dumps({{'x': {code}}})); sys.exit({code})\""
    return Measurement(name, name, (command,), 1.0, lambda runs: str(runs[0].raw["x"]), fresh=fresh)


def test_run_all_merges_a_subset_and_keeps_a_failed_entry(tmp_path):
    path = tmp_path / "numbers.json"
    path.write_text(json.dumps(_doc(old=[CommandRun("screwgrasp old", 1.0, {"x": 9})], bad=[])))
    stale = tmp_path / "stale"
    stale.mkdir()
    doc, failures = run_all(
        [_fake("good", 0, fresh=("stale",)), _fake("bad", 3)], path, root=tmp_path, logs=tmp_path / "logs"
    )
    assert not stale.exists(), "fresh paths are removed before the run"
    assert [f.name for f in failures] == ["bad"] and "exit status 3" in failures[0].reason
    written = json.loads(path.read_text())
    assert written == doc
    assert list(written["measurements"]) == ["good", "bad", "old"]
    assert written["measurements"]["good"]["runs"][0]["raw"] == {"x": 0}
    assert written["measurements"]["old"]["runs"][0]["raw"] == {"x": 9}, "entries not run are kept"
    assert written["measurements"]["bad"]["runs"] == [], "a failed run keeps the old entry"
    assert written["measurements"]["good"]["machine"]["cores"] >= 1


def test_argv_runs_readme_commands_with_this_interpreter():
    command = argv("screwgrasp bench socp --n 200 --json")
    assert command == [sys.executable, "-m", "screwgrasp", "bench", "socp", "--n", "200", "--json"]
    assert argv(".venv/bin/python bench/service_latency.py --json")[:2] == [sys.executable, "bench/service_latency.py"]
    assert argv("bench/load_test.sh 16 60 2") == ["bash", "bench/load_test.sh", "16", "60", "2"]
    assert argv("make client-check") == ["make", "client-check"]
