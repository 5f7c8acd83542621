"""The executed tasks' and the sequences' generated tables (docs/harness.md, docs/planner.md).

:data:`SEQUENCE_MEASUREMENTS` holds the registry's entries of issue #14: the sequence tasks, the
loaded tasks against both baselines, and what a sequence of screws costs a plan
(``bench/sequence_plan.py``); the renderers read only the numbers document they are given.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from models.names import DEFAULT_MODEL
from screwgrasp.numbers.measurement import (
    CommandRun,
    Measurement,
    markdown_table,
    percent,
    read_study,
    room_above,
    runs_of,
)

#: The paper's robot: successful trials per task (DESIGN.md section 10).
PAPER_ROBOT = {"pivot": "13/16", "pour": "10/11", "screw": "5/15"}
#: The command of the sequence-cost measurement.
SEQUENCE_COMMAND = ".venv/bin/python bench/sequence_plan.py --points 20000 --runs 30 --json"


def task_table(doc: Mapping[str, Any]) -> str:
    """docs/harness.md's task-success table: ours and the baseline per task and seed, both seeds.

    The ``tasks`` measurement's first two runs are the defaults (seeds 0 and 1); the next two,
    when present, plan the same trials with ``--rerank 0`` (ours only).
    """
    runs = runs_of(doc, "tasks")
    by_seed = [run.raw["summary"]["by_task"] for run in runs[:2]]
    unranked = [run.raw["summary"]["by_task"] for run in runs[2:4]]
    asks = {"pivot": "≥ 90 %", "pour": "≥ 95 %", "screw": "≥ 80 %"}
    turn = {"pivot": "30°", "pour": "90°", "screw": "90°"}
    head = ["task", "ours, seed 0", "baseline, seed 0", "ours, seed 1", "baseline, seed 1"]
    head += ["both seeds, ours vs baseline"]
    head += ["ours with `rerank=0`, both seeds"] if unranked else []
    head += ["issue #10 asks", "paper (real Panda)"]
    rows = []
    for task, paper in PAPER_ROBOT.items():
        cells = [f"{task} ({turn.get(task, '')})"]
        for t in by_seed:
            n = t[task]["executed"]
            cells += [f"**{t[task]['ours_success']}/{n}**", f"{t[task]['baseline_success']}/{n}"]
        ours, base, n = (sum(t[task][k] for t in by_seed) for k in ("ours_success", "baseline_success", "executed"))
        cells.append(f"**{ours}/{n}** vs {base}/{n}")
        if unranked:
            plain, m = (sum(t[task][k] for t in unranked) for k in ("ours_success", "executed"))
            cells.append(f"{plain}/{m}")
        rows.append([*cells, asks.get(task, ""), paper])
    errors = sum(t[task]["plan_errors"] for t in by_seed for task in t)
    trials = sum(t[task]["trials"] for t in by_seed for task in t)
    lines = markdown_table(head, ["---"] + ["---:"] * (len(head) - 1), rows)
    return "\n".join([*lines, "", f"Plan errors: {errors} of {trials} trials (`make numbers`, docs/numbers.json)."])


def study_table(doc: Mapping[str, Any]) -> str:
    """docs/harness.md's FGE table of the 400-trial protocol: the network and both baselines, one run."""
    overall = runs_of(doc, "study-400")[0].raw["report"]["overall"]
    names = {
        "network": f"**screwgrasp (network `{DEFAULT_MODEL}`, the default exact re-rank)**",
        "random": "random ranking (mean of 1,000 draws per trial)",
        "centre": "pose nearest the box centre",
    }
    rows = []
    for key, label in names.items():
        fge, at1 = overall["scores"][key]["fge"], overall["scores"][key]["fge_at_1"]
        fractions = (percent(fge["fraction_ge_0_9"]), percent(at1["fraction_ge_0_9"]))
        rows.append([label, f"{fge['median']:.3f}", fractions[0], f"{at1['median']:.3f}", fractions[1]])
    head = ["ranking (same run)", "FGE median", "FGE ≥ 0.9", "FGE@1 median", "FGE@1 ≥ 0.9"]
    return "\n".join(markdown_table(head, ["---"] + ["---:"] * 4, rows))


def _sequence_line(runs: Sequence[CommandRun]) -> str:
    cases = runs[0].raw["cases"]
    return "; ".join(f"{name} {row['p50_ms']:.1f} ms" for name, row in cases.items())


def sequence_cost(doc: Mapping[str, Any]) -> str:
    """docs/planner.md's table: each case's p50, segments, regrasps and scorers, the single plan first."""
    run = runs_of(doc, "sequence-cost")[0]
    rows = []
    for name, row in run.raw["cases"].items():
        samples = " / ".join(str(n) for n in row.get("samples", [1] * row["segments"]))
        rows.append([name, f"{row['p50_ms']:.1f}", str(row["segments"]), str(row["regrasps"])])
        rows[-1] += [" / ".join(row["scorers"]), samples]
    head = ["case", "p50 (ms)", "segments", "regrasps", "scorer per segment", "samples along each turn"]
    align = ["---", "---:", "---:", "---:", "---", "---"]
    return "\n".join([*markdown_table(head, align, rows), "", f"`{run.command}`."])


#: The sequence tasks of issue #14, as ``sim run --tasks`` names them.
SEQUENCE_TASKS = ("pivot_pour", "pour_return", "tumble")


def _sequence_study(seed: int) -> str:
    return (
        f"screwgrasp sim run --sensor d415 --objects 0 --screws 0 --tasks {','.join(SEQUENCE_TASKS)} "
        f"--task-trials 20 --seed {seed} --no-baseline --no-evaluate --out out/numbers/sequences-{seed} --json"
    )


def read_sequence_study(stdout: str, cwd: Path) -> Any:
    """``sim run --json`` of sequence tasks, with each task's regrasps from ``OUT/sequences/*.json``.

    Adds ``regrasps``: per task, ``planned`` and ``executed`` (``{count: trials}``).
    """
    doc = read_study(stdout, cwd)
    folder = cwd / doc["out"]
    regrasps: dict[str, dict[str, Counter[str]]] = {}
    for path in sorted((folder / "sequences").glob("*.json")):
        trial = json.loads(path.read_text())
        counts = regrasps.setdefault(trial["task"], {"planned": Counter(), "executed": Counter()})
        counts["planned"][str(trial["outcome"]["regrasps_planned"])] += 1
        counts["executed"][str(trial["outcome"]["regrasps"])] += 1
    doc["regrasps"] = {task: {k: dict(v) for k, v in c.items()} for task, c in regrasps.items()}
    return doc


def _sequence_tasks_line(runs: Sequence[CommandRun]) -> str:
    parts = []
    for task in SEQUENCE_TASKS:
        wins = " and ".join(f"{r.raw['summary']['by_task'][task]['ours_success']}/20" for r in runs)
        parts.append(f"{task} {wins}")
    return "; ".join(parts) + " (seeds 0 and 1; issue #14 asks ≥ 85 % each, 17/20)"


def sequence_tasks_table(doc: Mapping[str, Any]) -> str:
    """docs/harness.md's table: per sequence task and seed, successes and the regrasps planned and made."""
    runs = runs_of(doc, "sequence-tasks")
    head = ["task", "seed", "success", "regrasps planned (trials)", "regrasps made, successful or not (trials)"]
    rows = []
    for task in SEQUENCE_TASKS:
        for seed, run in enumerate(runs):
            row = run.raw["summary"]["by_task"][task]
            counts = run.raw["regrasps"].get(task, {})

            def shown(kind: str, counts: dict[str, Any] = counts) -> str:
                return ", ".join(f"{k}: {v}" for k, v in sorted(counts.get(kind, {}).items()))

            rows.append(
                [task, str(seed), f"**{row['ours_success']}/{row['executed']}**", shown("planned"), shown("executed")]
            )
    cmds = ", ".join(f"`{r.command}`" for r in runs)
    return "\n".join([*markdown_table(head, ["---", "---:", "---:", "---", "---"], rows), "", cmds + "."])


#: The loaded tasks of issue #14, as ``sim run --tasks`` names them.
LOADED_TASKS = ("pour_heavy", "screw_resist", "pivot_wall")
#: What issue #14 asks of them: ours at least this far above each baseline, on every task and seed.
LOADED_MARGIN = 0.20


def _loaded_study(seed: int) -> str:
    return (
        f"screwgrasp sim run --sensor d415 --objects 0 --screws 0 --tasks {','.join(LOADED_TASKS)} "
        f"--task-trials 20 --seed {seed} --no-evaluate --out out/numbers/loaded-{seed} --json"
    )


def _loaded_counts(run: CommandRun, task: str) -> tuple[int, int, int, int]:
    """``(ours, centre, top_down, executed)`` successes of one loaded task in one run."""
    row = run.raw["summary"]["by_task"][task]
    return row["ours_success"], row["baseline_success"], row.get("top_down_success", 0), row["executed"]


def _margin_met(run: CommandRun, task: str) -> bool:
    ours, centre, top, n = _loaded_counts(run, task)
    return n > 0 and ours - max(centre, top) >= LOADED_MARGIN * n - 1e-9


def _margin_reachable(run: CommandRun, task: str) -> bool:
    """Whether a grasp that never fails would meet the bar: the best baseline left room for it."""
    _, centre, top, n = _loaded_counts(run, task)
    return n > 0 and room_above(max(centre, top), n) >= 100.0 * LOADED_MARGIN - 1e-9


def _loaded_line(runs: Sequence[CommandRun]) -> str:
    parts = []
    for task in LOADED_TASKS:
        counts = [_loaded_counts(r, task) for r in runs]
        ours, centre, top, n = (sum(c[i] for c in counts) for i in range(4))
        parts.append(f"{task} {ours}/{n} vs centre {centre}/{n}, top-down {top}/{n}")
    met = sum(_margin_met(r, t) for r in runs for t in LOADED_TASKS)
    reachable = sum(_margin_reachable(r, t) for r in runs for t in LOADED_TASKS)
    return "; ".join(parts) + (
        f" (seeds 0 and 1; the +20-point bar met on {met} of {len(runs) * len(LOADED_TASKS)}, and within reach of"
        f" any grasp on {reachable}: where the best baseline failed in at least a fifth of the trials)"
    )


def loaded_tasks_table(doc: Mapping[str, Any]) -> str:
    """docs/harness.md's table: per loaded task and seed, ours against both baselines, and the +20-point bar."""
    runs = runs_of(doc, "loaded-tasks")
    head = [
        "task",
        "seed",
        "ours",
        "centre baseline",
        "top-down baseline",
        "ours − best baseline",
        "the most any grasp could be above it",
        "+20 points",
    ]
    rows = []
    for task in LOADED_TASKS:
        for seed, run in enumerate(runs):
            ours, centre, top, n = _loaded_counts(run, task)
            best = max(centre, top)
            gap = 100.0 * (ours - best) / n if n else 0.0
            cells = [f"**{ours}/{n}**", f"{centre}/{n}", f"{top}/{n}", f"{gap:+.0f} points"]
            cells.append(f"+{room_above(best, n):.0f} points")
            rows.append([task, str(seed), *cells, "met" if _margin_met(run, task) else "**not met**"])
    cmds = ", ".join(f"`{r.command}`" for r in runs)
    align = ["---", "---:", "---:", "---:", "---:", "---:", "---:", "---"]
    return "\n".join([*markdown_table(head, align, rows), "", cmds + "."])


#: The registry's entries of this module.
SEQUENCE_MEASUREMENTS = (
    Measurement(
        "sequence-tasks",
        "sequence tasks with the D415 sensor, executed with regrasps (20 each, seeds 0 and 1)",
        tuple(_sequence_study(seed) for seed in (0, 1)),
        500,
        _sequence_tasks_line,
        read=read_sequence_study,
        fresh=("out/numbers/sequences-0", "out/numbers/sequences-1"),
    ),
    Measurement(
        "loaded-tasks",
        "loaded tasks with the D415 sensor: ours, the centre and the top-down baselines (20 each, seeds 0 and 1)",
        tuple(_loaded_study(seed) for seed in (0, 1)),
        500,
        _loaded_line,
        read=read_study,
        fresh=("out/numbers/loaded-0", "out/numbers/loaded-1"),
    ),
    Measurement(
        "sequence-cost",
        "sequences of screws: a plan's cost against the single-screw plan (20,000 points)",
        (SEQUENCE_COMMAND,),
        60,
        _sequence_line,
        row=False,
    ),
)
