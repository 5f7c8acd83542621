"""The registry: every figure README.md quotes comes from one of these measurements.

The rows are in the order of the README's "Measured on this machine" table; the last entries feed
the opening paragraphs (the demo's and the tests' wall time, the metric's worked example). Each
``result`` function reads only its runs' raw output, so ``screwgrasp numbers render`` needs
nothing but docs/numbers.json (and the data families' sizes, for one estimate).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from models.names import DEFAULT_MODEL
from screwgrasp.numbers.exact_tables import MEASUREMENTS
from screwgrasp.numbers.measurement import (
    CommandRun,
    Measurement,
    percent,
    read_client_check,
    read_junit,
    read_locust_csv,
    read_study,
    span,
)
from screwgrasp.numbers.rescore_tables import RESCORE_MEASUREMENTS
from screwgrasp.numbers.task_tables import PAPER_ROBOT, SEQUENCE_MEASUREMENTS

#: The metric's worked example of the README (contacts, inward normals and task direction in {O}).
GRASP_EXAMPLE = '{"c1": [0, -0.03, 0], "n1": [0, 1, 0], "c2": [0, 0.03, 0], "n2": [0, -1, 0], "l": [1, 0, 0]}'
#: The paper's mean FGE on its real clouds (DESIGN.md section 10), beside ours.
PAPER_REAL_FGE = {"cheezit_cracker_box": ("CheezIt", "0.99"), "domino_sugar_box": ("Domino", "0.784")}
#: Cuboids of the short datagen runs (the full sets take 10-15 minutes).
DATAGEN_CUBOIDS = {"v1": 8, "v2": 16}
#: The true narrow side of bench cloud's box, millimetres (16 x 7 x 21 cm).
CLOUD_NARROW_MM = 70.0


def du_size(text: str) -> str:
    """A ``du -h`` size (``134M``) in words (``134 MiB``)."""
    units = {"K": "KiB", "M": "MiB", "G": "GiB"}
    return f"{text[:-1]} {units[text[-1]]}" if text[-1:] in units else f"{text} bytes"


def _socp(runs: Sequence[CommandRun]) -> str:
    r = runs[0].raw
    mismatches = f", {r['status_mismatches']} status mismatches" if r["status_mismatches"] else ""
    return (
        f"{r['fast_median_ms']:.2f} ms vs {r['reference_median_ms']:.1f} ms per solve ({r['speedup']:.0f}×), "
        f"agree to {r['max_abs_diff']:.0e} N m{mismatches}; {r['batch_ms_per_solve']:.2f} ms a pair in a batch call"
    )


def _datagen(runs: Sequence[CommandRun]) -> str:
    from models.data.chunks import family_spec

    v1, v2 = runs[0].raw, runs[1].raw
    full = family_spec("v1").cuboids
    minutes = v1["solves"] / v1["cuboids"] * full / v1["solves_per_s"] / 60
    return (
        f"{v1['solves_per_s']:,.0f} / {v2['solves_per_s']:,.0f} solves/s on {v1['workers']} workers "
        f"({v1['cuboids']} / {v2['cuboids']} cuboids, the Dask cluster's start-up included); "
        f"the full v1 set ({full} cuboids) at this rate: about {minutes:.1f} min"
    )


def _model_eval(runs: Sequence[CommandRun]) -> str:
    pivots, every = runs[0].raw["models"], runs[1].raw["models"]
    thin = runs[2].raw["models"] if len(runs) > 2 else None
    ours = DEFAULT_MODEL
    text = (
        f"Spearman {pivots[ours]['spearman_median']:.3f} (pivots), {every[ours]['spearman_median']:.3f} "
        f"(every screw family)"
        + (f" and {thin[ours]['spearman_median']:.3f} (thin and short boxes)" if thin else "")
        + f" for the default `{ours}`"
    )
    if "v1" in pivots and "v1" in every:
        text += (
            f"; the pivots-only `v1`: {pivots['v1']['spearman_median']:.3f} and {every['v1']['spearman_median']:.3f}"
        )
    return text


def _network(runs: Sequence[CommandRun]) -> str:
    r = runs[0].raw
    return f"{r['median_ms']:.1f} ms median, p99 {r['p99_ms']:.1f} ms ({r['threads']} torch threads)"


def _cloud_case(raw: dict[str, Any], case: str) -> dict[str, Any]:
    return next(row for row in raw["extents"] if row["case"] == case)


def _cloud(runs: Sequence[CommandRun]) -> str:
    raw = runs[0].raw
    sigma = _cloud_case(raw, "sigma 1 mm, 20000 points")
    strays = _cloud_case(raw, "sigma 1 mm, 2% strays within 3 cm")
    hint = next(row for row in raw["scenes"] if row["case"] == "hint")
    closer = [c for row in raw["real"] for c in row["closer"]]
    return (
        f"narrow side {CLOUD_NARROW_MM + sigma['robust_mean_mm'][1]:.1f} mm at sigma = 1 mm "
        f"(min/max {CLOUD_NARROW_MM + sigma['raw_mean_mm'][1]:.1f} mm); every extent within "
        f"{max(strays['robust_max_abs_mm']):.2f} mm with 2 % strays (min/max +{span(strays['raw_mean_mm'], 0)} mm); "
        f"a scene crop with a second box: centre within {max(hint['centre_error_mm']):.2f} mm; real clouds: "
        f"{sum(closer)} of {len(closer)} extents nearer the true box than min/max (docs/geometry.md)"
    )


def _plan(runs: Sequence[CommandRun]) -> str:
    r = runs[0].raw
    stages = r["stages_ms"]
    return (
        f"p50 {r['p50_ms']:.1f} ms, p99 {r['p99_ms']:.1f} ms (the filter {stages['condition']:.1f} ms, "
        f"the robust box {stages['box']:.1f} ms and the exact re-rank of issue #12 {stages.get('rerank', 0.0):.1f} ms, "
        "own stages); issue #10 asked 8 ms"
    )


def _real_fge(runs: Sequence[CommandRun]) -> str:
    rows = runs[0].raw
    clouds = []
    for name, (label, paper) in PAPER_REAL_FGE.items():
        mine = [r for r in rows if r["cloud"] == name]
        if mine:
            fge, at1 = span(r["fge"] for r in mine), span(r["fge_at_1"] for r in mine)
            clouds.append(f"{label} {fge} / {at1} (paper: {paper})")
    base = {
        b: f"{span(r['baselines'][b]['fge'] for r in rows)} / {span(r['baselines'][b]['fge_at_1'] for r in rows)}"
        for b in ("random", "centre")
    }
    return (
        f"{', '.join(clouds)}, both bottom edges; in the same run a random ranking {base['random']}, "
        f"the centre grasp {base['centre']}"
    )


def _service(runs: Sequence[CommandRun]) -> str:
    t = runs[0].raw["transports"]
    return (
        f"p50 binary {t['binary']['p50_ms']:.1f} ms ({t['binary']['server_total_ms']:.1f} ms of it the plan), "
        f"JSON {t['json']['p50_ms']:.1f} ms, gRPC {t['grpc']['p50_ms']:.1f} ms, with the robust filter"
    )


def _load(runs: Sequence[CommandRun]) -> str:
    r = runs[0].raw
    return (
        f"{int(r['Request Count']):,} plans, {int(r['Failure Count'])} errors, {r['Requests/s']:.1f} req/s, "
        f"p50 {r['50%']:.0f} ms, p99 {r['99%']:.0f} ms"
    )


def _fge_worker(runs: Sequence[CommandRun]) -> str:
    r = runs[0].raw
    per = {run["workers"]: run["trials_per_min"] for run in r["runs"]}
    text = ", ".join(f"{rate:,.0f} on {n}" for n, rate in sorted(per.items()) if n != 1)
    speedup = f" ({r['speedup']:.2f}×)" if r["speedup"] is not None else ""
    return (
        f"{per[1]:,.0f} trials/min on 1 worker, {text}{speedup}; one process without Dask: "
        f"{r['serial_trials_per_min']:,.0f}"
    )


def _study_400(runs: Sequence[CommandRun]) -> str:
    doc = runs[0].raw
    overall = doc["report"]["overall"]
    scored = overall["scored"]
    net, rnd, ctr = (overall["scores"][k] for k in ("network", "random", "centre"))
    refused = sum(task["plan_errors"] for task in doc["summary"]["by_task"].values())

    def at1(score: dict[str, Any]) -> str:
        return f"{score['fge_at_1']['median']:.3f} / {percent(score['fge_at_1']['fraction_ge_0_9'])}"

    def good(score: dict[str, Any]) -> str:
        return f"{round(score['fge']['fraction_ge_0_9'] * scored)} of {scored}"

    return (
        f"FGE@1 median {net['fge_at_1']['median']:.3f}, FGE@1 ≥ 0.9 on {percent(net['fge_at_1']['fraction_ge_0_9'])} "
        f"(random ranking {at1(rnd)}, centre grasp {at1(ctr)}); FGE median {net['fge']['median']:.2f}, FGE ≥ 0.9 "
        f"on {good(net)}, but a random ranking's median is {rnd['fge']['median']:.2f} and it reaches FGE ≥ 0.9 on "
        f"{good(rnd)} ({percent(rnd['fge']['fraction_ge_0_9'])}; centre grasp {ctr['fge']['median']:.2f} / "
        f"{percent(ctr['fge']['fraction_ge_0_9'])}; `out/numbers/study-400/fge/report.md`): FGE is lenient "
        f"(DESIGN.md §6), FGE@1 is the score that separates planners; {refused} of {overall['trials']} refused, "
        f"{overall['no_fge']} without FGE; {runs[0].wall_s:.0f} s"
        + "".join(f"; {_served(run, seed)}" for seed, run in enumerate(runs))
    )


def _served(run: CommandRun, seed: int) -> str:
    """FGE@1 ≥ 0.9 of one seed's run, overall and the objects with it on ≥ 80 % of their trials (issue #12)."""
    report = run.raw["report"]
    at_1 = report["overall"]["scores"]["network"]["fge_at_1"]["fraction_ge_0_9"]
    shares = [g["scores"]["network"]["fge_at_1"]["fraction_ge_0_9"] for g in report.get("objects", [])]
    shares = [s for s in shares if s is not None]
    served = sum(s >= 0.8 for s in shares)
    return f"seed {seed}: FGE@1 ≥ 0.9 on {percent(at_1)}, {served} of {len(shares)} objects on ≥ 80 % of their trials"


def _tasks(runs: Sequence[CommandRun]) -> str:
    """Both seeds at the defaults, ours against the baseline (the ``rerank=0`` runs are docs/harness.md's)."""
    by_seed = [run.raw["summary"]["by_task"] for run in runs[:2]]
    parts = []
    for task in PAPER_ROBOT:
        ours = " and ".join(f"{t[task]['ours_success']}/{t[task]['executed']}" for t in by_seed)
        base = " and ".join(f"{t[task]['baseline_success']}/{t[task]['executed']}" for t in by_seed)
        parts.append(f"{task} {ours} vs {base}")
    errors = sum(t[task]["plan_errors"] for t in by_seed for task in t)
    wall = span((run.wall_s for run in runs[:2]), 0)
    paper = ", ".join(PAPER_ROBOT.values())
    return f"{'; '.join(parts)}; {errors} plan errors; {wall} s a seed (paper's robot: {paper})"


def _client(runs: Sequence[CommandRun]) -> str:
    r = runs[0].raw
    return (
        f"{du_size(r['site_packages'])} of site-packages ({du_size(r['pip'])} of it pip, screwgrasp_client "
        f"{du_size(r['screwgrasp_client'])}), no torch/open3d/pybullet/cvxpy"
    )


def _demo(runs: Sequence[CommandRun]) -> str:
    return f"{runs[0].wall_s:.0f} s"


def _tests(runs: Sequence[CommandRun]) -> str:
    r = runs[0].raw
    failing = r["failures"] + r["errors"]
    note = f" ({failing} of them failing in the working tree measured)" if failing else ""
    return f"{r['tests'] - r['skipped']} tests in about {runs[0].wall_s:.0f} s{note}"


def _metric(runs: Sequence[CommandRun]) -> str:
    return f"eta = {runs[0].raw['eta']:.5f} N m"


#: The executed tasks' trials of ``make numbers`` (20 per task and seed).
TASK_TRIALS = "--objects 0 --screws 0 --tasks pivot,pour,screw --task-trials 20"


def _study(out: str, *options: str) -> str:
    return f"screwgrasp sim run --sensor d415 {' '.join(options)} --out out/numbers/{out} --json"


REGISTRY: tuple[Measurement, ...] = (
    Measurement("socp", "SOCP fast path vs cvxpy", ("screwgrasp bench socp --n 200 --json",), 10, _socp),
    Measurement(
        "datagen",
        "training data, v1 / v2, on a short run (a few cuboids each, a fresh `--out`)",
        tuple(
            f"screwgrasp datagen --family {f} --cuboids {n} --out out/numbers/datagen-{f} --json"
            for f, n in DATAGEN_CUBOIDS.items()
        ),
        45,
        _datagen,
        fresh=tuple(f"out/numbers/datagen-{f}" for f in DATAGEN_CUBOIDS),
    ),
    Measurement(
        "model-eval",
        "network ranking, 20 fresh cuboids of each family",
        tuple(f"screwgrasp model eval --family {f} --cuboids 20 --json" for f in ("v1", "v2", "v3")),
        240,
        _model_eval,
    ),
    Measurement(
        "network", "network inference, 1,000 pairs", ("screwgrasp bench network --pairs 1000 --json",), 5, _network
    ),
    Measurement(
        "cloud",
        "robust box against the truth, 16 × 7 × 21 cm, 20,000 points",
        ("screwgrasp bench cloud --seeds 5 --json",),
        10,
        _cloud,
    ),
    Measurement(
        "plan",
        "planner, 20,000 points, 1 mm noise, 2 % strays",
        ("screwgrasp bench plan --points 20000 --noise 0.001 --outliers 0.02 --json",),
        5,
        _plan,
    ),
    Measurement(
        "plan-sizes",
        "planner at 2,000 and 200,000 points (docs/planner.md's table)",
        (
            "screwgrasp bench plan --points 2000 --noise 0.001 --outliers 0.02 --json",
            "screwgrasp bench plan --points 200000 --noise 0.001 --outliers 0.02 --json",
        ),
        40,
        lambda runs: ", ".join(f"{run.raw['points']:,} points: p50 {run.raw['p50_ms']:.1f} ms" for run in runs),
        row=False,
    ),
    Measurement("real-fge", "FGE / FGE@1, real clouds, pivot", ("screwgrasp bench real-fge --json",), 5, _real_fge),
    Measurement(
        "service-latency",
        "service over loopback, 20,000 points, 100 requests a transport",
        (".venv/bin/python bench/service_latency.py --json",),
        20,
        _service,
    ),
    Measurement(
        "load",
        "load, 32 clients × 60 s, 2 service workers (locust)",
        ("bench/load_test.sh 32 60 2",),
        70,
        _load,
        read=read_locust_csv("out/locust_stats.csv", cpu="out/locust_cpu.json"),
        fresh=("out/locust_stats.csv", "out/locust_cpu.json"),
    ),
    Measurement(
        "fge-worker",
        "FGE worker, 200 trials of 3,000 points",
        ("screwgrasp bench fge --trials 200 --json",),
        40,
        _fge_worker,
    ),
    Measurement(
        "study-400",
        "the 400-trial protocol (40 objects × 10 random screws), D415 sensor, seeds 0 and 1",
        (
            _study("study-400", "--objects 40 --screws 10 --tasks random --task-trials 0"),
            _study("study-400-1", "--objects 40 --screws 10 --tasks random --task-trials 0 --seed 1"),
        ),
        120,
        _study_400,
        read=read_study,
        fresh=("out/numbers/study-400", "out/numbers/study-400-1"),
    ),
    Measurement(
        "tasks",
        "task success with the D415 sensor, ours vs the nearest-the-centre baseline (20 each, seeds 0 and 1)",
        (
            *(_study(f"tasks-{seed}", f"{TASK_TRIALS} --seed {seed}") for seed in (0, 1)),
            # the same trials planned without the exact re-rank (the baseline does not depend on it)
            *(
                _study(
                    f"tasks-{seed}-rerank0",
                    f"{TASK_TRIALS} --seed {seed} --rerank 0 --no-baseline --no-evaluate",
                )
                for seed in (0, 1)
            ),
        ),
        600,
        _tasks,
        read=read_study,
        fresh=tuple(f"out/numbers/tasks-{seed}{tail}" for tail in ("", "-rerank0") for seed in (0, 1)),
    ),
    *MEASUREMENTS,
    *SEQUENCE_MEASUREMENTS,
    *RESCORE_MEASUREMENTS,
    Measurement("client-check", "client install", ("make client-check",), 30, _client, read=read_client_check),
    Measurement(
        "demo",
        "the demo, once installed",
        ("screwgrasp demo --out out/numbers/demo --json",),
        50,
        _demo,
        read=read_study,
        row=False,
    ),
    Measurement(
        "tests",
        "the tests (`make test`'s selection), once installed",
        (".venv/bin/python -m pytest -q --junitxml=out/numbers/tests.xml",),
        120,
        _tests,
        read=read_junit("out/numbers/tests.xml"),
        fresh=("out/numbers/tests.xml",),
        ok_returncodes=(0, 1),
        row=False,
    ),
    Measurement(
        "metric-example",
        "the metric of the README's worked grasp",
        ("screwgrasp metric --request grasp.json --json",),
        5,
        _metric,
        files={"grasp.json": GRASP_EXAMPLE},
        row=False,
    ),
)


def by_name(names: Iterable[str] | None = None) -> list[Measurement]:
    """The registry's entries named ``names`` (all when ``None``), in registry order.

    Raises:
        KeyError: a name the registry does not hold.
    """
    if names is None:
        return list(REGISTRY)
    wanted = set(names)
    unknown = wanted - {m.name for m in REGISTRY}
    if unknown:
        raise KeyError(f"no measurement named {sorted(unknown)}; the registry holds {[m.name for m in REGISTRY]}")
    return [m for m in REGISTRY if m.name in wanted]
