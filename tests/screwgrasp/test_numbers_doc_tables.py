"""The docs' generated regions (screwgrasp/numbers/doc_tables.py): each table from hand-made numbers."""

import json

from screwgrasp.numbers import readme
from screwgrasp.numbers.doc_tables import DOC_BLOCKS, DOC_REGIONS, weights_by_family, weights_table
from screwgrasp.numbers.measurement import CommandRun
from screwgrasp.numbers.readme import regions, render
from tests.screwgrasp.test_numbers import NUMBERS, REPO, _doc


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
    # the rerank=0 runs (ours only) add a column: their seeds added by hand
    unranked = [seed((17, 0, 0), (19, 0, 0), (18, 0, 0)), seed((19, 0, 0), (18, 0, 0), (15, 0, 0))]
    doc["measurements"]["tasks"]["runs"] += unranked
    table = DOC_REGIONS["docs/harness.md"]["tasks-table"](doc)
    assert "| pivot (30°) | **20/20** | 9/20 | **18/20** | 11/20 | **38/40** vs 20/40 | 36/40 |" in table
    assert "| screw (90°) | **16/20** | 17/20 | **17/20** | 20/20 | **33/40** vs 37/40 | 33/40 |" in table
    assert "Plan errors: 3 of 120 trials" in table  # the defaults' trials only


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


def _eval(family, groups, v1, v2, v3):
    models = {
        name: {"spearman_median": s, "top10_fraction_median": t, "groups": groups}
        for name, (s, t) in (("v1", v1), ("v2", v2), ("v3", v3))
    }
    raw = {"family": family, "cuboids": 5, "seed": 7, "groups": groups, "models": models}
    return CommandRun(f"screwgrasp model eval --family {family} --cuboids 5 --json", 9.0, raw)


def test_the_model_eval_table_and_its_sentences():
    # One column per shipped model, the default (v2) in bold.
    runs = [
        _eval("v1", 5, (0.95, 1.0), (0.93, 1.0), (0.9, 0.875)),
        _eval("v2", 40, (0.25, 0.5), (0.85, 1.0), (0.8, 1.0)),
    ]
    doc = _doc(**{"model-eval": runs})
    table = _region("docs/network.md", "model-eval-table", doc)
    assert "| `v1` Spearman / top-10 | `v2` Spearman / top-10 | `v3` Spearman / top-10 |" in table
    assert "| v1 (pivots) | 5 (seed 7) | 5 | 0.9500 / 1.000 | **0.9300** / 1.000 | 0.9000 / 0.875 |" in table
    row = "| v2 (every screw family) | 5 (seed 7) | 40 | 0.2500 / 0.500 | **0.8500** / 1.000 | 0.8000 / 1.000 |"
    assert row in table
    assert _region("docs/network.md", "model-eval-v1-random", doc) == "poorly (Spearman 0.250)"
    assert _region("docs/network.md", "model-eval-pivots", doc) == "costs a little on pivots (0.9300 against 0.9500)"
    runs = [
        _eval("v1", 5, (0.5, 1.0), (0.6, 1.0), (0.75, 1.0)),
        _eval("v2", 40, (-0.01, 0.5), (0.9, 1.0), (0.8, 1.0)),
    ]
    doc = _doc(**{"model-eval": runs})
    assert _region("docs/network.md", "model-eval-v1-random", doc) == "no better than chance (Spearman -0.010)"
    assert _region("docs/network.md", "model-eval-pivots", doc) == "costs nothing on pivots (0.6000 against 0.5000)"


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
    assert [card["name"] for card in load_cards()] == ["v1", "v2", "v3"]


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


def test_the_rerank_table_from_hand_written_runs():
    """Per k: the fraction and median from the run, the objects at >= 80 % counted by hand, the cost."""
    from screwgrasp.numbers.exact_tables import RERANK_KS

    fge_runs, cost_runs = [], []
    for i, k in enumerate(RERANK_KS):
        objects = {"can": 0.5 + 0.1 * i, "box": 1.0, "duck": 0.75 + 0.05 * i, "none": None}
        raw = {"fge_at_1_fraction_ge_0_9": 0.5 + 0.1 * i, "fge_at_1_median": 0.9 + 0.01 * i, "objects": objects}
        raw["scorers"] = {"network": 30, "socp": 10}
        fge_runs.append(CommandRun(f"screwgrasp fge run --rerank {k}", 40.0, raw))
        cost_runs.append(
            CommandRun(
                f"screwgrasp bench plan --rerank {k}",
                3.0,
                {"stages_ms": {"rerank": 0.25 * k}, "p50_ms": 8.0 + 0.25 * k},
            )
        )
    table = DOC_REGIONS["docs/planner.md"]["rerank-table"](_doc(**{"rerank-fge": fge_runs, "rerank-cost": cost_runs}))
    rows = [line for line in table.splitlines() if line[:3].strip("| ").isdigit()]
    assert rows[0] == "| 0 | 50.0 % | 0.900 | 1 of 3 | can 50 %, duck 75 %, box 100 % | 0.00 | 8.0 |"
    # k = 16 (i = 3): can 0.8, duck 0.9, box 1.0: all three served
    assert rows[3] == "| 16 | 80.0 % | 0.930 | 3 of 3 | can 80 %, duck 90 %, box 100 % | 4.00 | 12.0 |"
    assert "10 of 40" in table


def test_the_sequence_tasks_table_from_hand_written_runs():
    def run(seed, wins, planned):
        by_task = {
            t: {"ours_success": w, "executed": 20}
            for t, w in zip(("pivot_pour", "pour_return", "tumble"), wins, strict=True)
        }
        regrasps = {
            t: {"planned": p, "executed": p}
            for t, p in zip(("pivot_pour", "pour_return", "tumble"), planned, strict=True)
        }
        raw = {"summary": {"by_task": by_task}, "regrasps": regrasps}
        return CommandRun(f"screwgrasp sim run --seed {seed}", 60.0, raw)

    doc = _doc(
        **{
            "sequence-tasks": [
                run(0, (18, 17, 20), ({"1": 20}, {"0": 19, "1": 1}, {"1": 20})),
                run(1, (19, 16, 20), ({"1": 20}, {"0": 20}, {"1": 18, "0": 2})),
            ]
        }
    )
    table = DOC_REGIONS["docs/harness.md"]["sequence-tasks-table"](doc)
    assert "| pivot_pour | 0 | **18/20** | 1: 20 | 1: 20 |" in table
    assert "| pour_return | 0 | **17/20** | 0: 19, 1: 1 | 0: 19, 1: 1 |" in table
    assert "| tumble | 1 | **20/20** | 0: 2, 1: 18 | 0: 2, 1: 18 |" in table


def _study_run(seed, tasks, fields, counts):
    """A study run whose summary gives each task's ``fields`` the ``counts`` (of 20 executed)."""
    by_task = {t: {**dict(zip(fields, c, strict=True)), "executed": 20} for t, c in zip(tasks, counts, strict=True)}
    return CommandRun(f"screwgrasp sim run --seed {seed}", 60.0, {"summary": {"by_task": by_task}})


def test_the_loaded_tasks_table_says_how_much_room_the_best_baseline_left():
    """Ours against the better baseline, and the most a grasp that never fails could stand above it (by hand)."""
    from screwgrasp.numbers.measurement import room_above
    from screwgrasp.numbers.task_tables import LOADED_TASKS

    assert room_above(16, 20) == 20.0 and room_above(19, 20) == 5.0 and room_above(0, 0) == 0.0

    def run(seed, counts):
        return _study_run(seed, LOADED_TASKS, ("ours_success", "baseline_success", "top_down_success"), counts)

    # seed 0: pour_heavy 20 vs 16 / 12 (+20, room +20: met); screw_resist 19 vs 17 / 18 (+5, room +10)
    runs = [run(0, ((20, 16, 12), (19, 17, 18), (18, 20, 10))), run(1, ((17, 10, 9), (20, 20, 20), (15, 14, 11)))]
    doc = _doc(**{"loaded-tasks": runs})
    table = DOC_REGIONS["docs/harness.md"]["loaded-tasks-table"](doc)
    assert "| pour_heavy | 0 | **20/20** | 16/20 | 12/20 | +20 points | +20 points | met |" in table
    assert "| screw_resist | 0 | **19/20** | 17/20 | 18/20 | +5 points | +10 points | **not met** |" in table
    assert "| pivot_wall | 0 | **18/20** | 20/20 | 10/20 | -10 points | +0 points | **not met** |" in table
    assert "| pour_heavy | 1 | **17/20** | 10/20 | 9/20 | +35 points | +50 points | met |" in table
    # room for +20 only where the better baseline failed in 4 or more of 20: pour_heavy both seeds, pivot_wall 1
    from screwgrasp.numbers.task_tables import SEQUENCE_MEASUREMENTS

    (loaded,) = [m for m in SEQUENCE_MEASUREMENTS if m.name == "loaded-tasks"]
    line = loaded.result(runs)
    assert "the +20-point bar met on 2 of 6, and within reach of any grasp on 3" in line


def test_the_rescore_table_says_how_much_room_the_sampler_left():
    """The re-ranked top against the sampler's own, and the room the sampler's own left (by hand)."""
    from screwgrasp.numbers.rescore_tables import DECIDING_TASKS, PLAIN_TASKS, RESCORE_MEASUREMENTS

    def run(seed, counts):
        fields = ("antipodal_scored_success", "antipodal_success", "ours_success")
        return _study_run(seed, (*DECIDING_TASKS, *PLAIN_TASKS), fields, counts)

    counts = ((20, 18, 20), (20, 10, 20), (16, 16, 17), (19, 15, 16), (20, 18, 20), (17, 18, 18))
    runs = [run(0, counts), run(1, counts)]
    table = DOC_REGIONS["docs/harness.md"]["rescore-tasks-table"](_doc(**{"rescore-tasks": runs}))
    assert "| pivot | 0 | **20/20** | 18/20 | +10 points | +10 points | +20 points: **not met** | 20/20 |" in table
    assert "| pour_heavy | 0 | **20/20** | 10/20 | +50 points | +50 points | +20 points: met | 20/20 |" in table
    assert "| screw | 1 | **17/20** | 18/20 | -5 points | +10 points | no worse: **not met** | 18/20 |" in table
    (tasks,) = [m for m in RESCORE_MEASUREMENTS if m.name == "rescore-tasks"]
    line = tasks.result(runs)
    # pour_heavy (room 50), screw_resist (room 20), pivot_wall (room 25) on both seeds: 6 of 8
    assert "of the 8 deciding task-seeds, +20 points was within reach of any order on 6" in line
    assert "issue #15's bar met on 6 of 12" in line  # pour_heavy and pivot_wall (+20), pour (no worse), both seeds
