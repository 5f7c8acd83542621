"""make numbers: README.md's figures are what docs/numbers.json says, and the registry reads outputs right."""

import json
import re
import sys
from pathlib import Path

import pytest

from screwgrasp.numbers import readme
from screwgrasp.numbers.doc_tables import DOC_BLOCKS, DOC_REGIONS, weights_by_family, weights_table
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
    text = by_name(["study-400"])[0].result([CommandRun("screwgrasp sim run …", 47.6, raw)])
    assert text.startswith("FGE@1 median 0.900, FGE@1 ≥ 0.9 on 50.0 % (random ranking 0.500 / 0.0 %, ")
    assert "centre grasp 0.700 / 25.0 %)" in text
    assert "FGE ≥ 0.9 on 317 of 400, but a random ranking's median is 0.94" in text
    assert "reaches FGE ≥ 0.9 on 326 of 400 (81.5 %; centre grasp 0.91 / 52.0 %;" in text
    assert text.endswith("2 of 400 refused, 0 without FGE; 48 s")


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


def test_the_docs_regions_are_what_render_makes_of_the_committed_numbers():
    doc = json.loads(NUMBERS.read_text())
    for name, known in DOC_REGIONS.items():
        text = (REPO / name).read_text()
        assert set(regions(text)) == set(known), name  # every region of the doc is there, once
        assert render(text, doc, known) == text, (
            f"{name} differs from docs/numbers.json: run `screwgrasp numbers render`"
        )
    assert {n for known in DOC_REGIONS.values() for n in known} >= DOC_BLOCKS, "a block no doc holds"
    assert DOC_REGIONS is readme.DOC_REGIONS and DOC_BLOCKS <= readme.BLOCKS, "the CLI renders what readme names"


def test_render_check_agrees_with_the_committed_docs():
    from typer.testing import CliRunner

    from screwgrasp.cli import app

    result = CliRunner().invoke(app, ["numbers", "render", "--check"])
    assert result.exit_code == 0, result.output
    assert "every region matches" in result.output


def test_the_task_table_adds_up_the_seeds():
    """The docs' task table from hand-written study summaries (the oracle: the counts added by hand)."""

    def seed(pivot, pour, screw):
        return {
            "command": "x",
            "wall_s": 1.0,
            "raw": {
                "summary": {
                    "by_task": {
                        task: {"trials": 20, "executed": 20, "ours_success": o, "baseline_success": b, "plan_errors": e}
                        for task, (o, b, e) in zip(("pivot", "pour", "screw"), (pivot, pour, screw), strict=True)
                    }
                }
            },
        }

    doc = {
        "measurements": {
            "tasks": {"runs": [seed((20, 9, 0), (19, 18, 1), (16, 17, 0)), seed((18, 11, 0), (20, 14, 0), (17, 20, 2))]}
        }
    }
    table = DOC_REGIONS["docs/harness.md"]["tasks-table"](doc)
    assert "| pivot (30°) | **20/20** | 9/20 | **18/20** | 11/20 | **38/40** vs 20/40 |" in table
    assert "| pour (90°) | **19/20** | 18/20 | **20/20** | 14/20 | **39/40** vs 32/40 |" in table
    assert "| screw (90°) | **16/20** | 17/20 | **17/20** | 20/20 | **33/40** vs 37/40 |" in table
    assert "Plan errors: 3 of 120 trials" in table


SOURCE = ": run by `make numbers` at commit `0000000000`, 2026-12-15, 2 cores; its raw output is in docs/numbers.json."


def _region(doc_file, name, doc):
    return DOC_REGIONS[doc_file][name](doc)


def test_the_socp_table_and_its_comparison_with_the_design():
    raw = {"n": 50, "infeasible": 4, "fast_median_ms": 0.25, "reference_median_ms": 17.25, "speedup": 69.0}
    raw |= {"max_abs_diff": 3.2e-10, "status_mismatches": 1, "batch_ms_per_solve": 0.125}
    doc = _doc(socp=[CommandRun("screwgrasp bench socp --n 50 --json", 3.0, raw)])
    table = _region("docs/socp.md", "socp-table", doc)
    assert "| 50 (4) | 0.250 | 17.2 | 69.0 | 3.2e-10 | 1 | 0.125 |" in table
    assert table.endswith("`screwgrasp bench socp --n 50 --json`" + SOURCE)
    assert _region("docs/socp.md", "socp-vs-design", doc) == (
        "In the run above the cvxpy path took 17.2 ms (above the range), the direct path 0.250 ms "
        "(below the range), and 0.125 ms per pair in a batch"
    )
    assert _region("docs/fge.md", "socp-max-diff", doc) == "3.2e-10 N m"


def _eval(family, groups, v1, v2):
    models = {
        name: {"spearman_median": s, "top10_fraction_median": t, "groups": groups}
        for name, (s, t) in (("v1", v1), ("v2", v2))
    }
    raw = {"family": family, "cuboids": 5, "seed": 7, "groups": groups, "models": models}
    return CommandRun(f"screwgrasp model eval --family {family} --cuboids 5 --json", 9.0, raw)


def test_the_model_eval_table_and_its_sentences():
    runs = [_eval("v1", 5, (0.95, 1.0), (0.9, 0.875)), _eval("v2", 40, (0.25, 0.5), (0.8, 1.0))]
    doc = _doc(**{"model-eval": runs})
    table = _region("docs/network.md", "model-eval-table", doc)
    assert "| v1 (pivots) | 5 (seed 7) | 5 | 0.9500 / 1.000 | **0.9000** / 0.875 |" in table
    assert "| v2 (every screw family) | 5 (seed 7) | 40 | 0.2500 / 0.500 | **0.8000** / 1.000 |" in table
    assert _region("docs/network.md", "model-eval-v1-random", doc) == "poorly (Spearman 0.250)"
    assert _region("docs/network.md", "model-eval-pivots", doc) == "costs a little on pivots (0.9000 against 0.9500)"
    runs = [_eval("v1", 5, (0.5, 1.0), (0.75, 1.0)), _eval("v2", 40, (-0.01, 0.5), (0.8, 1.0))]
    doc = _doc(**{"model-eval": runs})
    assert _region("docs/network.md", "model-eval-v1-random", doc) == "no better than chance (Spearman -0.010)"
    assert _region("docs/network.md", "model-eval-pivots", doc) == "costs nothing on pivots (0.7500 against 0.5000)"


def test_the_network_table():
    raw = {"model": "v2", "pairs": 1000, "repeats": 50, "threads": 1, "median_ms": 1.125, "p99_ms": 2.5}
    table = _region("docs/network.md", "network-table", _doc(network=[CommandRun("screwgrasp bench network", 2, raw)]))
    assert "| `v2` | 1,000 | 50 | 1 | **1.12** | 2.50 | ≤ 2 |" in table


def _card(name, optimizer, by_screw):
    return {
        "name": name,
        "families": ["v1", "v2"] if name == "v2" else ["v1"],
        "points": {"train": 12000, "held_out": 3000},
        "cuboids": {"train": 8, "held_out": 2},
        "training": {"optimizer": optimizer, "lr": 0.01, "momentum": 0.5, "batch_size": 64},
        "epochs": 10,
        "train_loss": 0.0125,
        "held_out_loss": 0.25,
        "held_out_spearman_median": 0.875,
        "held_out_top10_fraction_median": 0.5,
        "held_out_groups": 6,
        "wall_s": 90.0,
        "held_out_by_family": {"v1": {"spearman_median": 0.9}, "v2": {"spearman_median": 0.85}},
        "held_out_by_screw_family": {k: {"spearman_median": v, "top10_fraction_median": 1.0} for k, v in by_screw},
    }


def test_the_shipped_weights_table_from_hand_written_cards():
    cards = [_card("v1", "sgd", [("pivot", 0.9)]), _card("v2", "adam", [("random", 0.8), ("long_axis", 0.7)])]
    table = weights_table(cards, default="v2")
    assert (
        "| `v1` | v1 (10 cuboids) | SGD, lr 0.01, momentum 0.5, batch 64, 10 epochs | 12,000 / 3,000 "
        "| 0.01250 / 0.25000 | **0.8750** (6 groups) | 0.500 | 1.5 min |"
    ) in table
    assert "| `v2` (default) | v1 + v2 (10 cuboids) | Adam, lr 0.01, batch 64, 10 epochs |" in table
    assert weights_by_family(cards[1]) == (
        "`v2` on its held-out cuboids by family: v1 **0.9000**, v2 **0.8500**; by screw family: "
        "long axis 0.7000, random 0.8000 (top-10 fraction 1.0 for every family)"
    )


def test_the_shipped_cards_are_read_and_the_default_is_the_registry_s():
    from models.registry import DEFAULT_MODEL
    from screwgrasp.numbers.doc_tables import DEFAULT_MODEL as SHOWN
    from screwgrasp.numbers.doc_tables import load_cards

    assert SHOWN == DEFAULT_MODEL
    assert [card["name"] for card in load_cards()] == ["v1", "v2"]


def test_the_service_latency_table_marks_a_missed_target():
    transports = {
        "binary": {"p50_ms": 12.25, "p99_ms": 30.0, "server_total_ms": 8.5},
        "json": {"p50_ms": 61.0, "p99_ms": 200.0, "server_total_ms": 20.0},
        "grpc": {"p50_ms": 20.0, "p99_ms": 25.5, "server_total_ms": 9.0},
    }
    raw = {"points": 20000, "requests": 10, "transports": transports}
    table = _region("docs/service.md", "service-latency-table", _doc(**{"service-latency": [CommandRun("x", 9, raw)]}))
    assert "| binary float32 (HTTP) | **12.2** | 30.0 | 8.5 | ≤ 20 (met) |" in table
    assert "| JSON (HTTP) | **61.0** | 200.0 | 20.0 | ≤ 60 (**missed**) |" in table
    assert "| gRPC | **20.0** | 25.5 | 9.0 | ≤ 20 (met) |" in table
    assert "10 requests a transport, 20,000 points. `x`" + SOURCE in table


def test_the_load_table_and_little_s_law():
    raw = {"Request Count": 6000.0, "Failure Count": 2.0, "Requests/s": 100.0, "Average Response Time": 150.0}
    raw |= {"50%": 140.0, "95%": 300.0, "99%": 410.0, "Max Response Time": 612.4}
    doc = _doc(load=[CommandRun("bench/load_test.sh 16 60 2", 70, raw)])
    assert "| 6,000 | **2** | 100.0 | 140 | 300 | 410 | 612 |" in _region("docs/service.md", "load-table", doc)
    assert _region("docs/service.md", "load-queue", doc) == (
        "each request waits for about 14 others (100.0 req/s × 150 ms mean response ≈ 15 in flight); "
        "the service sustains about 100 plans a second"
    )


def test_the_fge_worker_table_and_sentence():
    runs = [
        {"workers": 1, "trials_per_min": 900.0, "startup_s": 3.0, "wall_s": 16.25},
        {"workers": 2, "trials_per_min": 1600.0, "startup_s": 4.0, "wall_s": 11.5},
    ]
    raw = {"serial_trials_per_min": 1000.0, "serial_median_s": 0.045, "runs": runs, "speedup": 1600 / 900}
    doc = _doc(**{"fge-worker": [CommandRun("screwgrasp bench fge --trials 200 --json", 30, raw)]})
    table = _region("docs/fge.md", "fge-worker-table", doc)
    assert "| serial, one process (no Dask) | **1,000** | — | — |" in table
    assert "| `fge run`, 1 worker | **900** | 3.0 | 16.2 |" in table
    assert "| `fge run`, 2 workers | **1,600** | 4.0 | 11.5 |" in table
    assert "Speed-up, 2 workers over 1: **1.78×**." in table
    assert _region("docs/fge.md", "fge-worker-prose", doc) == (
        "a synthetic trial cost 45 ms (the serial loop's median), one worker ran at 90.0 % of the serial loop's "
        "rate, and at the rate of 2 workers the 400-trial protocol's evaluation takes about 15 s of work plus "
        "4.0 s of start-up"
    )


def test_the_real_fge_random_range():
    rows = [{"baselines": {"random": {"fge": f}}} for f in (0.52, 0.4449, 0.61)]
    assert _region("docs/fge.md", "real-fge-random", _doc(**{"real-fge": [CommandRun("x", 1, rows)]})) == "0.44–0.61"


def test_the_short_datagen_line():
    def run(family, cuboids, solves, infeasible, wall, rate):
        raw = {"family": family, "cuboids": cuboids, "solves": solves, "infeasible_fraction": infeasible}
        return CommandRun(f"datagen {family}", wall + 1, raw | {"wall_s": wall, "solves_per_s": rate, "workers": 2})

    doc = _doc(datagen=[run("v1", 4, 120000, 0.0, 12.0, 10000.0), run("v2", 8, 80000, 0.25, 5.0, 16000.0)])
    line = _region("docs/data.md", "datagen-short", doc)
    assert "v1: 4 cuboids, 120,000 solves, 0.0 % infeasible, 12.0 s, **10,000 solves/s**" in line
    assert "v2: 8 cuboids, 80,000 solves, 25.0 % infeasible, 5.0 s, **16,000 solves/s**" in line
    assert line.endswith("`datagen v1`, `datagen v2`" + SOURCE)
