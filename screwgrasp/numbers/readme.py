"""Rewrite the marked regions of README.md from docs/numbers.json alone; the prose stays hand-written.

A region is ``<!-- numbers:NAME -->…<!-- /numbers -->``, inline (a figure inside a sentence or
a table cell) or a block (``measured``: the machine line and the "Measured" table). Only the text
between the markers is rewritten. The table shows the commands numbers.json says were run, which
a test holds to the registry's.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Mapping
from typing import Any

from screwgrasp.numbers.entries import PAPER_ROBOT, REGISTRY, by_name, percent
from screwgrasp.numbers.measurement import CommandRun

#: One marked region: its name and the text between the markers.
REGION = re.compile(r"<!-- numbers:(?P<name>[a-z0-9-]+) -->(?P<body>.*?)<!-- /numbers -->", re.DOTALL)
OPEN, CLOSE = "<!-- numbers:", "<!-- /numbers -->"


def runs_of(doc: Mapping[str, Any], name: str) -> list[CommandRun]:
    """The stored runs of measurement ``name``.

    Raises:
        KeyError: numbers.json has no entry for it.
    """
    try:
        entry = doc["measurements"][name]
    except KeyError:
        raise KeyError(f"docs/numbers.json has no {name!r}; run `screwgrasp numbers run --only {name}`") from None
    return [CommandRun.from_dict(run) for run in entry["runs"]]


def result(doc: Mapping[str, Any], name: str) -> str:
    """The README text of measurement ``name`` from its stored runs."""
    return by_name([name])[0].result(runs_of(doc, name))


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _machine_words(host: Mapping[str, Any]) -> str:
    return (
        f"{host['cpu']}, {host['cores']} cores, {host['memory_gib']} GiB, Python {host['python']}, "
        f"torch {host['torch']}"
    )


def provenance(doc: Mapping[str, Any], names: list[str]) -> str:
    """Where the table's numbers come from: machines, commits and dates of its entries."""
    entries = [doc["measurements"][n] for n in names]
    machines = sorted({json.dumps(e["machine"], sort_keys=True) for e in entries})
    commits = sorted({str(e["commit"])[:10] for e in entries})
    dates = sorted({str(e["date"])[:10] for e in entries})
    dirty = " with the working tree's uncommitted changes" if any(e["dirty"] for e in entries) else ""
    when = dates[0] if len(dates) == 1 else f"{dates[0]} to {dates[-1]}"
    return (
        f"Measured by `make numbers` (docs/numbers.json, which keeps each command's raw output) on "
        f"{'; '.join(_machine_words(json.loads(m)) for m in machines)}, at commit "
        f"{', '.join(f'`{c}`' for c in commits)}{dirty}, {when}. Timings are medians on a shared 2-core "
        f"machine (other jobs ran beside them): they move by tens of percent between runs."
    )


def measured(doc: Mapping[str, Any]) -> str:
    """The machine line and the "Measured" table: one row per registry entry with ``row``."""
    rows = [m for m in REGISTRY if m.row]
    lines = [provenance(doc, [m.name for m in rows]), "", "| what | command | result |", "| --- | --- | --- |"]
    for m in rows:
        runs = runs_of(doc, m.name)
        commands = "<br>".join(f"`{_cell(run.command)}`" for run in runs)
        lines.append(f"| {_cell(m.what)} | {commands} | {_cell(m.result(runs))} |")
    return "\n".join(lines)


def status_plan(doc: Mapping[str, Any]) -> str:
    """The Status table's plan latency beside issue #10's 8 ms."""
    p50 = float(runs_of(doc, "plan")[0].raw["p50_ms"])
    return f"plan latency {p50:.1f} ms, " + ("within the 8 ms asked" if p50 <= 8 else "not the 8 ms asked")


def slowest_test(doc: Mapping[str, Any]) -> str:
    """How long the slowest test of the same run took (its setup, call and teardown)."""
    return f"{float(runs_of(doc, 'tests')[0].raw['slowest_s']):.0f} s"


def total_time(doc: Mapping[str, Any]) -> str:
    """How long the registry's commands took together, as last measured."""
    seconds = sum(run.wall_s for m in REGISTRY if m.name in doc["measurements"] for run in runs_of(doc, m.name))
    return f"about {seconds / 60:.0f} min"


def metric_example(doc: Mapping[str, Any]) -> str:
    """The worked grasp of the README (the very file the measurement ran on) and its eta."""
    grasp = doc["measurements"]["metric-example"]["files"]["grasp.json"]
    return f"`{grasp}` ({result(doc, 'metric-example')})"


#: Every region README.md may hold, by name; block regions get a paragraph of their own.
REGIONS: dict[str, Callable[[Mapping[str, Any]], str]] = {
    "measured": measured,
    "status-plan": status_plan,
    "demo": lambda doc: result(doc, "demo"),
    "tests": lambda doc: result(doc, "tests"),
    "slowest-test": slowest_test,
    "metric-example": metric_example,
    "total-time": total_time,
}


def _task_table(doc: Mapping[str, Any]) -> str:
    """docs/harness.md's task-success table: ours and the baseline per task and seed, both seeds."""
    runs = runs_of(doc, "tasks")
    by_seed = [run.raw["summary"]["by_task"] for run in runs]
    asks = {"pivot": "≥ 90 %", "pour": "≥ 95 %", "screw": "≥ 80 %"}
    turn = {"pivot": "30°", "pour": "90°", "screw": "90°"}
    lines = [
        "| task | ours, seed 0 | baseline, seed 0 | ours, seed 1 | baseline, seed 1 | both seeds, ours vs baseline "
        "| issue #10 asks | paper (real Panda) |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for task, paper in PAPER_ROBOT.items():
        cells = []
        for t in by_seed:
            cells += [
                f"**{t[task]['ours_success']}/{t[task]['executed']}**",
                f"{t[task]['baseline_success']}/{t[task]['executed']}",
            ]
        ours = sum(t[task]["ours_success"] for t in by_seed)
        base = sum(t[task]["baseline_success"] for t in by_seed)
        runs_n = sum(t[task]["executed"] for t in by_seed)
        both = f"**{ours}/{runs_n}** vs {base}/{runs_n}"
        lines.append(
            f"| {task} ({turn.get(task, '')}) | {' | '.join(cells)} | {both} | {asks.get(task, '')} | {paper} |"
        )
    errors = sum(t[task]["plan_errors"] for t in by_seed for task in t)
    trials = sum(t[task]["trials"] for t in by_seed for task in t)
    lines += ["", f"Plan errors: {errors} of {trials} trials (`make numbers`, docs/numbers.json)."]
    return "\n".join(lines)


def _study_table(doc: Mapping[str, Any]) -> str:
    """docs/harness.md's FGE table of the 400-trial protocol: the network and both baselines, one run."""
    overall = runs_of(doc, "study-400")[0].raw["report"]["overall"]
    names = {
        "network": "**screwgrasp (network `v2`)**",
        "random": "random ranking (mean of 1,000 draws per trial)",
        "centre": "pose nearest the box centre",
    }
    lines = [
        "| ranking (same run) | FGE median | FGE ≥ 0.9 | FGE@1 median | FGE@1 ≥ 0.9 |",
        "| --- | ---: | ---: | ---: | ---: |",
    ]
    for key, label in names.items():
        score = overall["scores"][key]
        lines.append(
            f"| {label} | {score['fge']['median']:.3f} | {percent(score['fge']['fraction_ge_0_9'])} | "
            f"{score['fge_at_1']['median']:.3f} | {percent(score['fge_at_1']['fraction_ge_0_9'])} |"
        )
    return "\n".join(lines)


def _plan_cells(raw: Mapping[str, Any], bold: bool = False) -> str:
    """A row of docs/planner.md's latency table from ``bench plan --json``, between its outer pipes."""
    stages = raw["stages_ms"]
    order = ("validate", "condition", "box", "faces", "score", "region", "poses")
    cells = " | ".join(f"{stages[name]:.2f}" for name in order)
    mark = "**" if bold else ""
    return f"{raw['points']:,} | {mark}{raw['p50_ms']:.1f}{mark} | {mark}{raw['p99_ms']:.1f}{mark} | {cells}"


def _plan_row(doc: Mapping[str, Any]) -> str:
    """docs/planner.md's 20,000-point row (the markers sit inside the row's first and last cells)."""
    return _plan_cells(runs_of(doc, "plan")[0].raw, bold=True)


def _plan_size(index: int) -> Callable[[Mapping[str, Any]], str]:
    """docs/planner.md's 2,000-point (0) or 200,000-point (1) row."""
    return lambda doc: _plan_cells(runs_of(doc, "plan-sizes")[index].raw)


def _signed(values: list[float], digits: int) -> str:
    return ", ".join(f"{v:+.{digits}f}".replace("-", "−") for v in values)


def _cloud_extents(doc: Mapping[str, Any]) -> str:
    """docs/geometry.md's table of the robust box against the truth (``bench cloud``), mm."""
    raw = runs_of(doc, "cloud")[0].raw
    lines = [
        "| cloud | robust: mean error | robust: largest \\|error\\| | min/max: mean error | plans (of 5) |",
        "| --- | --- | --- | --- | ---: |",
    ]
    for row in raw["extents"]:
        case = re.sub(r"(\d{4,})", lambda m: f"{int(m.group(1)):,}", row["case"]).replace("%", " %")
        largest = ", ".join(f"{v:.2f}" for v in row["robust_max_abs_mm"])
        lines.append(
            f"| {case} | {_signed(row['robust_mean_mm'], 2)} | {largest} | {_signed(row['raw_mean_mm'], 1)} "
            f"| {row['planned']} |"
        )
    return "\n".join(lines)


def _cloud_real(doc: Mapping[str, Any]) -> str:
    """docs/geometry.md's table of the real clouds: raw fit, robust fit and the true box, mm."""
    names = {"cheezit_cracker_box": "CheezIt cracker box", "domino_sugar_box": "Domino sugar box"}
    lines = [
        "| cloud | raw (min/max) | robust | true (YCB) | robust nearer? |",
        "| --- | --- | --- | --- | --- |",
    ]
    for row in runs_of(doc, "cloud")[0].raw["real"]:

        def box(values: list[float]) -> str:
            return " × ".join(f"{v:.1f}" for v in values)

        nearer = ", ".join("yes" if c else "**no**" for c in row["closer"])
        true = " × ".join(f"{v:.0f}" for v in row["true_mm"])
        label = f"{names.get(row['cloud'], row['cloud'])} ({row['points']:,} points)"
        lines.append(f"| {label} | {box(row['raw_mm'])} | {box(row['robust_mm'])} | {true} | {nearer} |")
    return "\n".join(lines)


def _real_fge(doc: Mapping[str, Any]) -> str:
    """docs/fge.md's table of FGE on the real clouds, with both baselines of the same run."""
    names = {"cheezit_cracker_box": ("CheezIt", "0.99"), "domino_sugar_box": ("Domino sugar", "0.784")}
    lines = [
        "| cloud | edge | occupied cells | FGE | FGE@1 | random FGE | random FGE@1 | centre FGE | centre FGE@1 "
        "| paper's mean FGE |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for row in runs_of(doc, "real-fge")[0].raw:
        name, paper = names.get(row["cloud"], (row["cloud"], "—"))
        rnd, ctr = row["baselines"]["random"], row["baselines"]["centre"]
        lines.append(
            f"| {name} | {row['edge'].replace('-', '−')} | {row['occupied_cells']} | **{row['fge']:.3f}** "
            f"| **{row['fge_at_1']:.3f}** | {rnd['fge']:.3f} | {rnd['fge_at_1']:.3f} | {ctr['fge']:.3f} "
            f"| {ctr['fge_at_1']:.3f} | {paper} |"
        )
    return "\n".join(lines)


#: The regions of the docs that ``render`` rewrites too, by file (relative to the repository).
DOC_REGIONS: dict[str, dict[str, Callable[[Mapping[str, Any]], str]]] = {
    "docs/harness.md": {"tasks-table": _task_table, "study-400-table": _study_table},
    "docs/planner.md": {"plan-2k": _plan_size(0), "plan-20k": _plan_row, "plan-200k": _plan_size(1)},
    "docs/geometry.md": {"cloud-extents": _cloud_extents, "cloud-real": _cloud_real},
    "docs/fge.md": {"real-fge-table": _real_fge},
}
BLOCKS = frozenset({"measured", "tasks-table", "study-400-table", "cloud-extents", "cloud-real", "real-fge-table"})


def regions(text: str) -> dict[str, str]:
    """``{name: text between the markers}`` of every region of ``text``.

    Raises:
        ValueError: a marker without its pair, or a region named twice.
    """
    found = [(m["name"], m["body"]) for m in REGION.finditer(text)]
    if text.count(OPEN) != len(found) or text.count(CLOSE) != len(found):
        raise ValueError(f"unpaired numbers markers: {text.count(OPEN)} opened, {text.count(CLOSE)} closed")
    names = [name for name, _ in found]
    if len(set(names)) != len(names):
        raise ValueError(f"a region is marked twice: {names}")
    return dict(found)


def render(
    text: str, doc: Mapping[str, Any], known: Mapping[str, Callable[[Mapping[str, Any]], str]] | None = None
) -> str:
    """``text`` with every region's body rewritten from ``doc``; everything outside the markers kept.

    Args:
        text: README.md's text, or a doc's (then ``known`` is its :data:`DOC_REGIONS` entry).
        doc: The numbers.
        known: The regions the text may hold (README.md's :data:`REGIONS` by default).

    Raises:
        ValueError: unpaired markers, or a region no renderer knows.
        KeyError: numbers.json lacks a measurement a region needs.
    """
    renderers = REGIONS if known is None else known
    unknown = set(regions(text)) - set(renderers)
    if unknown:
        raise ValueError(f"unknown numbers regions {sorted(unknown)}; known: {sorted(renderers)}")

    def body(match: re.Match[str]) -> str:
        name = match["name"]
        new = renderers[name](doc)
        if name in BLOCKS:
            new = f"\n\n{new}\n\n"
        return f"{OPEN}{name} -->{new}{CLOSE}"

    return REGION.sub(body, text)
