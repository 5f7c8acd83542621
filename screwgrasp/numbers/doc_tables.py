"""The docs' generated tables and figures: each renderer turns docs/numbers.json into one marked region.

:data:`DOC_REGIONS` names, per doc file, the renderer of each ``<!-- numbers:NAME -->`` region;
:data:`DOC_BLOCKS` the regions that are a block (a table, with a paragraph of their own) rather
than a figure inside a sentence. Every renderer reads only the numbers document it is given, but
for the shipped-weights table, which reads the model cards (``models/weights/*/card.json``, in the
repository). :mod:`screwgrasp.numbers.readme` renders README.md's own regions and holds the machinery.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from models.names import DEFAULT_MODEL
from screwgrasp.numbers.exact_tables import rerank_table
from screwgrasp.numbers.measurement import markdown_table as _table
from screwgrasp.numbers.measurement import percent, runs_of, span
from screwgrasp.numbers.rescore_tables import rescore_table, score_cost
from screwgrasp.numbers.task_tables import (
    loaded_tasks_table,
    sequence_cost,
    sequence_tasks_table,
    study_table,
    task_table,
)

Renderer = Callable[[Mapping[str, Any]], str]
#: The shipped weights' directory (one folder per model, each with its ``card.json``).
WEIGHTS = Path(__file__).resolve().parents[2] / "models" / "weights"
OPTIMISERS = {"sgd": "SGD", "adam": "Adam"}


def _raw(doc: Mapping[str, Any], name: str, index: int = 0) -> Any:
    return runs_of(doc, name)[index].raw


def _source(doc: Mapping[str, Any], name: str) -> str:
    """The line under a generated table: its commands, the commit, date and core count of the run."""
    commands = ", ".join(f"`{run.command}`" for run in runs_of(doc, name))
    entry = doc["measurements"][name]
    dirty = " with uncommitted changes" if entry.get("dirty") else ""
    cores = entry.get("machine", {}).get("cores")
    return (
        f"{commands}: run by `make numbers` at commit `{str(entry.get('commit'))[:10]}`{dirty}, "
        f"{str(entry.get('date'))[:10]}, {cores} cores; its raw output is in docs/numbers.json."
    )


def _measured(
    doc: Mapping[str, Any], name: str, head: list[str], align: list[str], rows: list[list[str]], note: str = ""
) -> str:
    """A generated table of measurement ``name``, then ``note`` and its :func:`_source` line."""
    return "\n".join([*_table(head, align, rows), "", note + _source(doc, name)])


def _versus(value: float, lo: float, hi: float) -> str:
    return "below the range" if value < lo else "above the range" if value > hi else "within the range"


def _plan_cells(raw: Mapping[str, Any], bold: bool = False) -> str:
    """A row of docs/planner.md's latency table from ``bench plan --json``, between its outer pipes."""
    order = ("validate", "condition", "box", "faces", "score", "rerank", "region", "poses")
    cells = " | ".join(f"{raw['stages_ms'].get(name, 0.0):.2f}" for name in order)
    mark = "**" if bold else ""
    return f"{raw['points']:,} | {mark}{raw['p50_ms']:.1f}{mark} | {mark}{raw['p99_ms']:.1f}{mark} | {cells}"


def _plan_size(name: str, index: int, bold: bool = False) -> Renderer:
    """A row of docs/planner.md (the markers sit inside the row's first and last cells)."""
    return lambda doc: _plan_cells(_raw(doc, name, index), bold)


def _signed(values: list[float], digits: int) -> str:
    return ", ".join(f"{v:+.{digits}f}".replace("-", "−") for v in values)


def _box(values: list[float], digits: int = 1) -> str:
    return " × ".join(f"{v:.{digits}f}" for v in values)


def _cloud_extents(doc: Mapping[str, Any]) -> str:
    """docs/geometry.md's table of the robust box against the truth (``bench cloud``), mm."""
    rows = []
    for row in _raw(doc, "cloud")["extents"]:
        case = re.sub(r"(\d{4,})", lambda m: f"{int(m.group(1)):,}", row["case"]).replace("%", " %")
        largest = ", ".join(f"{v:.2f}" for v in row["robust_max_abs_mm"])
        rows.append(
            [case, _signed(row["robust_mean_mm"], 2), largest, _signed(row["raw_mean_mm"], 1), str(row["planned"])]
        )
    head = ["cloud", "robust: mean error", "robust: largest \\|error\\|", "min/max: mean error", "plans (of 5)"]
    return "\n".join(_table(head, ["---"] * 4 + ["---:"], rows))


def _cloud_real(doc: Mapping[str, Any]) -> str:
    """docs/geometry.md's table of the real clouds: raw fit, robust fit and the true box, mm."""
    names = {"cheezit_cracker_box": "CheezIt cracker box", "domino_sugar_box": "Domino sugar box"}
    rows = []
    for row in _raw(doc, "cloud")["real"]:
        nearer = ", ".join("yes" if c else "**no**" for c in row["closer"])
        label = f"{names.get(row['cloud'], row['cloud'])} ({row['points']:,} points)"
        rows.append([label, _box(row["raw_mm"]), _box(row["robust_mm"]), _box(row["true_mm"], 0), nearer])
    return "\n".join(_table(["cloud", "raw (min/max)", "robust", "true (YCB)", "robust nearer?"], ["---"] * 5, rows))


def _real_fge(doc: Mapping[str, Any]) -> str:
    """docs/fge.md's table of FGE on the real clouds, with both baselines of the same run."""
    names = {"cheezit_cracker_box": ("CheezIt", "0.99"), "domino_sugar_box": ("Domino sugar", "0.784")}
    rows = []
    for row in _raw(doc, "real-fge"):
        name, paper = names.get(row["cloud"], (row["cloud"], "—"))
        rnd, ctr = row["baselines"]["random"], row["baselines"]["centre"]
        scores = [f"{s:.3f}" for s in (rnd["fge"], rnd["fge_at_1"], ctr["fge"], ctr["fge_at_1"])]
        edge = row["edge"].replace("-", "−")
        rows.append([name, edge, str(row["occupied_cells"]), f"**{row['fge']:.3f}**", f"**{row['fge_at_1']:.3f}**"])
        rows[-1] += [*scores, paper]
    head = ["cloud", "edge", "occupied cells", "FGE", "FGE@1", "random FGE", "random FGE@1", "centre FGE"]
    return "\n".join(_table([*head, "centre FGE@1", "paper's mean FGE"], ["---"] * 10, rows))


def _real_fge_random(doc: Mapping[str, Any]) -> str:
    """docs/fge.md: the range of the random baseline's FGE over the real clouds and edges."""
    return span(row["baselines"]["random"]["fge"] for row in _raw(doc, "real-fge"))


def _socp_table(doc: Mapping[str, Any]) -> str:
    """docs/socp.md: ``bench socp``'s fast path against the cvxpy reference, one run, and its command."""
    r = _raw(doc, "socp")
    head = ["instances (infeasible)", "fast_median_ms", "reference_median_ms", "speedup", "max_abs_diff (N m)"]
    row = [f"{r['n']} ({r['infeasible']})", f"{r['fast_median_ms']:.3f}", f"{r['reference_median_ms']:.1f}"]
    row += [f"{r['speedup']:.1f}", f"{r['max_abs_diff']:.1e}", str(r["status_mismatches"])]
    row.append(f"{r['batch_ms_per_solve']:.3f}")
    return _measured(doc, "socp", [*head, "status mismatches", "batch ms/solve"], ["---:"] * 7, [row])


def _socp_vs_design(doc: Mapping[str, Any]) -> str:
    """docs/socp.md: this run's two paths against the design's figures (cvxpy 13–16 ms, direct 0.3–0.45 ms)."""
    r = _raw(doc, "socp")
    ref, fast = r["reference_median_ms"], r["fast_median_ms"]
    return (
        f"In the run above the cvxpy path took {ref:.1f} ms ({_versus(ref, 13, 16)}), the direct path "
        f"{fast:.3f} ms ({_versus(fast, 0.3, 0.45)}), and {r['batch_ms_per_solve']:.3f} ms per pair in a batch"
    )


def _socp_max_diff(doc: Mapping[str, Any]) -> str:
    """docs/fge.md: how closely the fast SOCP path agreed with cvxpy in ``bench socp``, N m."""
    return f"{_raw(doc, 'socp')['max_abs_diff']:.1e} N m"


def load_cards(weights: Path = WEIGHTS) -> list[dict[str, Any]]:
    """The shipped models' cards (``weights/*/card.json``), by name."""
    return [json.loads(path.read_text()) for path in sorted(weights.glob("*/card.json"))]


def _default_card() -> dict[str, Any]:
    for card in load_cards():
        if card["name"] == DEFAULT_MODEL:
            return card
    raise KeyError(f"no model card {WEIGHTS / DEFAULT_MODEL / 'card.json'}")


def weights_table(cards: Sequence[Mapping[str, Any]], default: str = DEFAULT_MODEL) -> str:
    """docs/network.md's record of the training runs: one row per model card (held-out cuboids)."""
    rows = []
    for c in cards:
        t = c["training"]
        momentum = f", momentum {t['momentum']:g}" if t["optimizer"] == "sgd" else ""
        optimiser = f"{OPTIMISERS.get(t['optimizer'], t['optimizer'])}, lr {t['lr']:g}"
        cuboids = c["cuboids"]["train"] + c["cuboids"]["held_out"]
        rows.append(
            [
                f"`{c['name']}`" + (" (default)" if c["name"] == default else ""),
                f"{' + '.join(c['families'])} ({cuboids} cuboids)",
                f"{optimiser}{momentum}, batch {t['batch_size']}, {c['epochs']} epochs",
                f"{c['points']['train']:,} / {c['points']['held_out']:,}",
                f"{c['train_loss']:.5f} / {c['held_out_loss']:.5f}",
                f"**{c['held_out_spearman_median']:.4f}** ({c['held_out_groups']} groups)",
                f"{c['held_out_top10_fraction_median']:.3f}",
                f"{c['wall_s'] / 60:.1f} min",
            ]
        )
    head = ["model", "trained on", "optimiser", "train / held-out points", "train / held-out loss"]
    head += ["held-out Spearman (median)", "top-10 fraction (median)", "wall time"]
    return "\n".join(_table(head, ["---"] * 8, rows))


def weights_by_family(card: Mapping[str, Any]) -> str:
    """docs/network.md: one card's held-out Spearman by data family and by screw family."""
    families = ", ".join(f"{k} **{v['spearman_median']:.4f}**" for k, v in card["held_out_by_family"].items())
    screws = card["held_out_by_screw_family"]
    order = sorted(screws, key=lambda k: (k != "pivot", k))
    by_screw = ", ".join(f"{k.replace('_', ' ')} {screws[k]['spearman_median']:.4f}" for k in order)
    top10 = {v["top10_fraction_median"] for v in screws.values()}
    top = f"top-10 fraction {top10.pop():.1f} for every family" if len(top10) == 1 else "top-10 fractions differ"
    return f"`{card['name']}` on its held-out cuboids by family: {families}; by screw family: {by_screw} ({top})"


def _model_eval_table(doc: Mapping[str, Any]) -> str:
    """docs/network.md: both shipped models ranked on fresh cuboids of each family (``model eval``)."""
    labels = {"v1": "v1 (pivots)", "v2": "v2 (every screw family)", "v3": "v3 (thin and short boxes, all screws)"}
    runs = runs_of(doc, "model-eval")
    names = sorted(runs[0].raw["models"])
    rows = []
    for run in runs:
        r, models = run.raw, run.raw["models"]
        cells = [labels.get(r["family"], r["family"]), f"{r['cuboids']} (seed {r['seed']})", str(r["groups"])]
        for name in names:
            s = f"{models[name]['spearman_median']:.4f}"
            cells.append(f"{f'**{s}**' if name == DEFAULT_MODEL else s} / {models[name]['top10_fraction_median']:.3f}")
        rows.append(cells)
    head = ["family", "fresh cuboids", "groups", *(f"`{name}` Spearman / top-10" for name in names)]
    return _measured(doc, "model-eval", head, ["---"] * len(head), rows)


def _model_eval_model(doc: Mapping[str, Any], family: str, model: str) -> float:
    run = next(run for run in runs_of(doc, "model-eval") if run.raw["family"] == family)
    return float(run.raw["models"][model]["spearman_median"])


def _model_eval_v1_random(doc: Mapping[str, Any]) -> str:
    """docs/network.md: how the pivots-only ``v1`` ranks fresh v2 cuboids (every screw family)."""
    s = _model_eval_model(doc, "v2", "v1")
    words = "no better than chance" if abs(s) < 0.2 else "poorly" if s < 0.5 else "fairly well"
    return f"{words} (Spearman {s:.3f})"


def _model_eval_pivots(doc: Mapping[str, Any]) -> str:
    """docs/network.md: the default model against the pivots-only ``v1`` on fresh pivots."""
    v1, ours = _model_eval_model(doc, "v1", "v1"), _model_eval_model(doc, "v1", DEFAULT_MODEL)
    return f"{'costs nothing' if ours >= v1 else 'costs a little'} on pivots ({ours:.4f} against {v1:.4f})"


def _network_table(doc: Mapping[str, Any]) -> str:
    """docs/network.md: ``bench network``'s inference time of 1,000 pairs, one run, against the 2 ms budget."""
    r = _raw(doc, "network")
    row = [f"`{r['model']}`", f"{r['pairs']:,}", str(r["repeats"]), str(r["threads"])]
    row += [f"**{r['median_ms']:.2f}**", f"{r['p99_ms']:.2f}", "≤ 2"]
    head = ["model", "pairs", "timed calls", "torch threads", "median (ms)", "p99 (ms)", "budget (ms)"]
    return _measured(doc, "network", head, ["---"] + ["---:"] * 6, [row])


def _service_latency_table(doc: Mapping[str, Any]) -> str:
    """docs/service.md: client-side p50/p99 per transport, the planner's own time and the p50 targets."""
    r = _raw(doc, "service-latency")
    labels = {"binary": ("binary float32 (HTTP)", 20), "json": ("JSON (HTTP)", 60), "grpc": ("gRPC", 20)}
    rows = []
    for key, t in r["transports"].items():
        label, most = labels.get(key, (key, None))
        target = "—" if most is None else f"≤ {most} ({'met' if t['p50_ms'] <= most else '**missed**'})"
        rows.append([label, f"**{t['p50_ms']:.1f}**", f"{t['p99_ms']:.1f}", f"{t['server_total_ms']:.1f}", target])
    head = ["transport", "p50 (ms)", "p99 (ms)", "`timing_ms.total`, last request (ms)", "p50 target (ms)"]
    note = f"{r['requests']} requests a transport, {r['points']:,} points. "
    return _measured(doc, "service-latency", head, ["---"] + ["---:"] * 4, rows, note)


def _load_table(doc: Mapping[str, Any]) -> str:
    """docs/service.md: the locust run's aggregated row (requests, failures, rate, percentiles)."""
    r = _raw(doc, "load")
    row = [f"{int(r['Request Count']):,}", f"**{int(r['Failure Count'])}**", f"{r['Requests/s']:.1f}"]
    row += [f"{r[k]:.0f}" for k in ("50%", "95%", "99%", "Max Response Time")]
    generator = r.get("load_generator")
    row.append("–" if generator is None else f"{100 * generator['share_of_cores']:.0f} %")
    head = ["requests", "failures", "req/s", "median (ms)", "p95 (ms)", "p99 (ms)", "max (ms)", "locust's CPU"]
    return _measured(doc, "load", head, ["---:"] * 8, [row])


def _load_queue(doc: Mapping[str, Any]) -> str:
    """docs/service.md: requests in flight by Little's law (rate × mean response time) and the rate."""
    r = _raw(doc, "load")
    rate, mean = r["Requests/s"], r["Average Response Time"]
    in_flight = rate * mean / 1000
    return (
        f"each request waits for about {in_flight - 1:.0f} others ({rate:.1f} req/s × {mean:.0f} ms mean "
        f"response ≈ {in_flight:.0f} in flight); the service sustains about {rate:.0f} plans a second"
    )


def _fge_worker_table(doc: Mapping[str, Any]) -> str:
    """docs/fge.md: ``bench fge``'s rates, serial and on LocalClusters, their start-up and the speed-up."""
    r = _raw(doc, "fge-worker")
    rows = [["serial, one process (no Dask)", f"**{r['serial_trials_per_min']:,.0f}**", "—", "—"]]
    for run in r["runs"]:
        n = run["workers"]
        label = f"`fge run`, {n} worker{'s' if n != 1 else ''}"
        rows.append([label, f"**{run['trials_per_min']:,.0f}**", f"{run['startup_s']:.1f}", f"{run['wall_s']:.1f}"])
    head = ["", "trials/min (start-up excluded)", "cluster start + network load (s)", "wall (s)"]
    speedup = f"Speed-up, 2 workers over 1: **{r['speedup']:.2f}×**. " if r.get("speedup") is not None else ""
    return _measured(doc, "fge-worker", head, ["---", "---:", "---:", "---:"], rows, speedup)


def _fge_worker_prose(doc: Mapping[str, Any]) -> str:
    """docs/fge.md: a trial's serial cost, one worker against the serial loop, and the 400 trials' work."""
    r = _raw(doc, "fge-worker")
    per = {run["workers"]: run for run in r["runs"]}
    most = per[max(per)]
    work = 400 / most["trials_per_min"] * 60
    return (
        f"a synthetic trial cost {r['serial_median_s'] * 1000:.0f} ms (the serial loop's median), one worker ran at "
        f"{percent(per[1]['trials_per_min'] / r['serial_trials_per_min'])} of the serial loop's rate, and at the rate "
        f"of {max(per)} workers the 400-trial protocol's evaluation takes about {work:.0f} s of work plus "
        f"{most['startup_s']:.1f} s of start-up"
    )


def _datagen_short(doc: Mapping[str, Any]) -> str:
    """docs/data.md: the short datagen runs of ``make numbers`` (a few cuboids each), their rates."""
    runs = [run.raw for run in runs_of(doc, "datagen")]
    each = "; ".join(
        f"{r['family']}: {r['cuboids']} cuboids, {r['solves']:,} solves, {percent(r['infeasible_fraction'])} "
        f"infeasible, {r['wall_s']:.1f} s, **{r['solves_per_s']:,.0f} solves/s**"
        for r in runs
    )
    return (
        f"`make numbers` reruns datagen on a few cuboids a family (a fresh `--out`, {runs[0]['workers']} workers, "
        f"the cluster's start-up included, so the rates are rough): {each}. " + _source(doc, "datagen")
    )


#: The regions of the docs that ``render`` rewrites too, by file (relative to the repository).
DOC_REGIONS: dict[str, dict[str, Renderer]] = {
    "docs/harness.md": {
        "tasks-table": task_table,
        "study-400-table": study_table,
        "sequence-tasks-table": sequence_tasks_table,
        "loaded-tasks-table": loaded_tasks_table,
        "rescore-tasks-table": rescore_table,
    },
    "docs/planner.md": {
        "plan-2k": _plan_size("plan-sizes", 0),
        "plan-20k": _plan_size("plan", 0, bold=True),
        "plan-200k": _plan_size("plan-sizes", 1),
        "rerank-table": rerank_table,
        "sequence-cost-table": sequence_cost,
        "score-cost": score_cost,
    },
    "docs/geometry.md": {"cloud-extents": _cloud_extents, "cloud-real": _cloud_real},
    "docs/fge.md": {
        "real-fge-table": _real_fge,
        "real-fge-random": _real_fge_random,
        "socp-max-diff": _socp_max_diff,
        "fge-worker-table": _fge_worker_table,
        "fge-worker-prose": _fge_worker_prose,
    },
    "docs/socp.md": {"socp-table": _socp_table, "socp-vs-design": _socp_vs_design},
    "docs/network.md": {
        "weights-table": lambda doc: weights_table(load_cards()),
        "weights-by-family": lambda doc: weights_by_family(_default_card()),
        "model-eval-table": _model_eval_table,
        "model-eval-v1-random": _model_eval_v1_random,
        "model-eval-pivots": _model_eval_pivots,
        "network-table": _network_table,
    },
    "docs/service.md": {
        "service-latency-table": _service_latency_table,
        "load-table": _load_table,
        "load-queue": _load_queue,
        "plan-response": lambda doc: (
            "{response_bytes:,} bytes for {poses} poses at the default include, "
            "{response_bytes_all:,} bytes with every part included".format(**_raw(doc, "plan"))
        ),
    },
    "docs/data.md": {"datagen-short": _datagen_short},
}
#: The doc regions that are blocks (a paragraph of their own): every ``*-table`` and three more; the
#: others sit inside a sentence or a table cell.
DOC_BLOCKS = frozenset(
    {name for known in DOC_REGIONS.values() for name in known if name.endswith("-table")}
    | {"cloud-extents", "cloud-real", "datagen-short"}
)
