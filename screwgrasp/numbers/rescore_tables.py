"""Issue #15's re-scoring measurements: what a score costs, and a generator's grasps re-ranked in the harness.

:data:`RESCORE_MEASUREMENTS` holds the registry's entries: ``score-cost`` (``bench/score_cost.py``)
and ``rescore-tasks``, the harness's study on cylinders and the URDF objects where every executed
trial runs ours, a task-agnostic antipodal sampler's own top grasp, and the sampler's grasps
re-ranked by ``POST /v1/score`` (docs/harness.md). :func:`rescore_table` renders docs/harness.md's
table; the renderers read only the numbers document they are given.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from screwgrasp.numbers.measurement import CommandRun, Measurement, markdown_table, read_study, room_above, runs_of

#: The command of the cost measurement.
SCORE_COST_COMMAND = ".venv/bin/python bench/score_cost.py --json"
#: The study's tasks: where the grasp decides the outcome (the pivot, the loaded tasks), and pour and screw.
DECIDING_TASKS = ("pivot", "pour_heavy", "screw_resist", "pivot_wall")
PLAIN_TASKS = ("pour", "screw")
#: What issue #15 asks: the re-ranked top at least this far above the sampler's own on the deciding tasks.
RESCORE_MARGIN = 0.20


def _rescore_study(seed: int) -> str:
    tasks = ",".join((*DECIDING_TASKS, *PLAIN_TASKS))
    return (
        f"screwgrasp sim run --sensor d415 --objects 0 --screws 0 --tasks {tasks} --task-trials 20 --seed {seed} "
        f"--arms ours,antipodal,antipodal_scored --objects-kind cylinder,urdf --no-evaluate "
        f"--out out/numbers/rescore-{seed} --json"
    )


def _counts(run: CommandRun, task: str) -> tuple[int, int, int, int]:
    """``(scored, sampler, ours, executed)`` successes of one task in one run."""
    row = run.raw["summary"]["by_task"][task]
    return row["antipodal_scored_success"], row["antipodal_success"], row["ours_success"], row["executed"]


def _met(run: CommandRun, task: str) -> bool:
    scored, sampler, _, n = _counts(run, task)
    if task in DECIDING_TASKS:
        return n > 0 and scored - sampler >= RESCORE_MARGIN * n - 1e-9
    return scored >= sampler


def _reachable(run: CommandRun, task: str) -> bool:
    """Whether a re-rank that never fails would meet the +20 points: the sampler's own top left room for it."""
    _, sampler, _, n = _counts(run, task)
    return n > 0 and room_above(sampler, n) >= 100.0 * RESCORE_MARGIN - 1e-9


def _rescore_line(runs: Sequence[CommandRun]) -> str:
    parts = []
    for task in (*DECIDING_TASKS, *PLAIN_TASKS):
        counts = [_counts(r, task) for r in runs]
        scored, sampler, ours, n = (sum(c[i] for c in counts) for i in range(4))
        parts.append(f"{task} {scored}/{n} re-ranked vs {sampler}/{n} the sampler's own (ours {ours}/{n})")
    met = sum(_met(r, t) for r in runs for t in (*DECIDING_TASKS, *PLAIN_TASKS))
    reachable = sum(_reachable(r, t) for r in runs for t in DECIDING_TASKS)
    return "; ".join(parts) + (
        f" (seeds 0 and 1; issue #15's bar met on {met} of {len(runs) * 6} task-seeds; of the"
        f" {len(runs) * len(DECIDING_TASKS)} deciding task-seeds, +20 points was within reach of any order on"
        f" {reachable}: where the sampler's own top failed in at least a fifth of the trials)"
    )


def rescore_table(doc: Mapping[str, Any]) -> str:
    """docs/harness.md's table: per task and seed, the sampler's top, its grasps re-ranked by score, ours."""
    runs = runs_of(doc, "rescore-tasks")
    head = [
        "task",
        "seed",
        "re-ranked by `score`",
        "sampler's own top",
        "difference",
        "the most any order could be above it",
        "issue #15 asks",
        "ours (plan)",
    ]
    rows = []
    for task in (*DECIDING_TASKS, *PLAIN_TASKS):
        for seed, run in enumerate(runs):
            scored, sampler, ours, n = _counts(run, task)
            gap = 100.0 * (scored - sampler) / n if n else 0.0
            ask = "+20 points" if task in DECIDING_TASKS else "no worse"
            verdict = f"{ask}: {'met' if _met(run, task) else '**not met**'}"
            room = f"+{room_above(sampler, n):.0f} points"
            cells = [f"**{scored}/{n}**", f"{sampler}/{n}", f"{gap:+.0f} points", room, verdict, f"{ours}/{n}"]
            rows.append([task, str(seed), *cells])
    cmds = ", ".join(f"`{r.command}`" for r in runs)
    align = ["---", "---:", "---:", "---:", "---:", "---:", "---", "---:"]
    return "\n".join([*markdown_table(head, align, rows), "", cmds + "."])


def _cost_line(runs: Sequence[CommandRun]) -> str:
    r = runs[0].raw
    parts = [f"{row['k']} candidates {row['ms']['total']:.0f} ms" for row in r["score"]]
    per = [row["contacts_ms_per_candidate"] for row in r["score"]]
    closing = f"{min(per):.2f}–{max(per):.2f} ms a candidate to close the fingers"
    return f"{', '.join(parts)} ({closing}); a plan of the same cloud {r['plan_ms']:.1f} ms"


def score_cost(doc: Mapping[str, Any]) -> str:
    """docs/planner.md's paragraph: the score of 10, 100 and 500 candidates and a plan of the same cloud."""
    runs = runs_of(doc, "score-cost")
    entry = doc["measurements"]["score-cost"]
    when = f"commit `{str(entry.get('commit'))[:10]}`, {str(entry.get('date'))[:10]}"
    return f"{_cost_line(runs)} (`{runs[0].command}`, medians of 7, {when}; docs/numbers.json)."


#: The registry's entries of this module.
RESCORE_MEASUREMENTS = (
    Measurement(
        "score-cost",
        "re-scoring K candidate grasps, 20,000 points, against a plan of the same cloud",
        (SCORE_COST_COMMAND,),
        30,
        _cost_line,
    ),
    Measurement(
        "rescore-tasks",
        "a task-agnostic antipodal sampler's grasps re-ranked by `score`, cylinders and URDF objects "
        "(20 each, seeds 0 and 1)",
        tuple(_rescore_study(seed) for seed in (0, 1)),
        2400,
        _rescore_line,
        read=read_study,
        fresh=("out/numbers/rescore-0", "out/numbers/rescore-1"),
    ),
)
