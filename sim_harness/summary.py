"""What a study produced: one record per trial, success rates per task and object, the Markdown summary."""

from __future__ import annotations

from collections import defaultdict
from dataclasses import asdict, dataclass, field
from typing import Any


@dataclass(frozen=True)
class TrialRecord:
    """One trial of the study.

    Attributes:
        trial_id: The trial file's id.
        object: Object name.
        task: Task name.
        points: Points sent to the service.
        plan_ms: Round trip of the plan request, milliseconds.
        ours: Outcome with our top feasible pose (None when not executed).
        baseline: Outcome with the baseline pose (None when not executed).
        ours_rank: Rank of the executed pose among the service's (None when none was feasible).
        widened: The region had no feasible pose and the executed one came from the widened plan.
        error: Why the trial could not be planned, if so.
        top_down: Outcome with the top-down baseline's pose (loaded tasks; None otherwise).
        arms: Outcomes of the re-rank arms (:mod:`sim_harness.rescore_arms`), by arm name.
    """

    trial_id: str
    object: str
    task: str
    points: int
    plan_ms: float
    ours: dict[str, Any] | None = None
    baseline: dict[str, Any] | None = None
    ours_rank: int | None = None
    error: str | None = None
    widened: bool = False
    top_down: dict[str, Any] | None = None
    arms: dict[str, dict[str, Any]] = field(default_factory=dict)


@dataclass(frozen=True)
class StudySummary:
    """Success per task for ours and the baseline.

    Attributes:
        trials: Trial files written.
        executed: Trials executed.
        by_task: ``{task: {"trials", "ours_success", "baseline_success", "ours_rate", "baseline_rate"}}``,
            with ``{arm}_success`` and ``{arm}_rate`` for the top-down baseline and the re-rank arms run.
        by_object: The same per ``object/task``.
        wall_s: Seconds.
        renderer: ``egl`` or ``tiny``.
        records: Every trial.
        sensor: Depth sensor model of the captures.
    """

    trials: int
    executed: int
    by_task: dict[str, dict[str, Any]]
    by_object: dict[str, dict[str, Any]]
    wall_s: float
    renderer: str
    records: list[TrialRecord] = field(default_factory=list)
    sensor: str = "d415"

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (``summary.json``)."""
        return asdict(self)


def progress_line(rec: TrialRecord) -> str:
    """One line about a finished trial (the study's progress output)."""
    if rec.error:
        return f"{rec.trial_id}: {rec.error}"
    if rec.ours is None:
        return f"{rec.trial_id}: planned ({rec.points} points, {rec.plan_ms:.0f} ms)"
    base = "" if rec.baseline is None else f"; baseline {'ok' if rec.baseline['success'] else rec.baseline['stage']}"
    if rec.top_down is not None:
        base += f"; top-down {'ok' if rec.top_down['success'] else rec.top_down['stage']}"
    for arm, out in rec.arms.items():
        base += f"; {arm} {'ok' if out['success'] else out['stage']}"
    ours = "ok" if rec.ours["success"] else f"{rec.ours['stage']} {rec.ours['reason'][:60]}"
    return f"{rec.trial_id}: ours {ours}{base}"


def _rates(recs: list[TrialRecord]) -> dict[str, Any]:
    ours = [r.ours["success"] for r in recs if r.ours is not None]
    base = [r.baseline["success"] for r in recs if r.baseline is not None]
    top = [r.top_down["success"] for r in recs if r.top_down is not None]
    out = {
        "trials": len(recs),
        "executed": len(ours),
        "ours_success": int(sum(ours)),
        "baseline_success": int(sum(base)),
        "ours_rate": sum(ours) / len(ours) if ours else None,
        "baseline_rate": sum(base) / len(base) if base else None,
        "plan_errors": sum(1 for r in recs if r.error),
    }
    if top:
        out.update(top_down_success=int(sum(top)), top_down_rate=sum(top) / len(top))
    for arm in dict.fromkeys(a for r in recs for a in r.arms):
        done = [r.arms[arm]["success"] for r in recs if arm in r.arms]
        out.update({f"{arm}_success": int(sum(done)), f"{arm}_rate": sum(done) / len(done)})
    return out


def summarise(records: list[TrialRecord], wall_s: float, renderer: str, sensor: str = "d415") -> StudySummary:
    """Success per task and per object/task of a list of trials."""
    by_task: dict[str, list[TrialRecord]] = defaultdict(list)
    by_object: dict[str, list[TrialRecord]] = defaultdict(list)
    for r in records:
        by_task[r.task].append(r)
        by_object[f"{r.object}/{r.task}"].append(r)
    return StudySummary(
        trials=len(records),
        executed=sum(1 for r in records if r.ours is not None),
        by_task={k: _rates(v) for k, v in sorted(by_task.items())},
        by_object={k: _rates(v) for k, v in sorted(by_object.items())},
        wall_s=wall_s,
        renderer=renderer,
        records=records,
        sensor=sensor,
    )


def to_markdown(summary: StudySummary) -> str:
    """Success per task (ours and the baseline) as Markdown."""
    lines = [
        "# Study summary",
        "",
        f"{summary.trials} trials, {summary.executed} executed, {summary.wall_s:.0f} s, renderer {summary.renderer}, "
        f"sensor {summary.sensor}.",
        "",
        "| task | trials | executed | ours | baseline (nearest the centre) | baseline (top-down) | plan errors |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for task, r in summary.by_task.items():
        ours = f"{r['ours_success']}/{r['executed']}" if r["executed"] else "–"
        base = f"{r['baseline_success']}/{r['executed']}" if r["baseline_rate"] is not None else "–"
        top = f"{r['top_down_success']}/{r['executed']}" if r.get("top_down_rate") is not None else "–"
        lines.append(f"| {task} | {r['trials']} | {r['executed']} | {ours} | {base} | {top} | {r['plan_errors']} |")
    lines += _arms_table(summary)
    failures = [r for r in summary.records if r.ours is not None and not r.ours["success"]]
    if failures:
        lines += ["", "## Failures (ours)", "", "| trial | stage | reason |", "| --- | --- | --- |"]
        lines += [f"| {r.trial_id} | {r.ours['stage']} | {r.ours['reason'][:120]} |" for r in failures if r.ours]
    return "\n".join(lines) + "\n"


def _arms_table(summary: StudySummary) -> list[str]:
    """The re-rank arms' success per task beside ours (no lines when none ran)."""
    arms = list(dict.fromkeys(a for r in summary.records for a in r.arms))
    if not arms:
        return []
    head = " | ".join(arms)
    lines = ["", "## Re-rank arms", "", f"| task | ours | {head} |", "| --- | ---: |" + " ---: |" * len(arms)]
    for task, r in summary.by_task.items():
        if not r["executed"]:
            continue
        cells = [f"{r[f'{a}_success']}/{r['executed']}" if f"{a}_success" in r else "–" for a in arms]
        lines.append(f"| {task} | {r['ours_success']}/{r['executed']} | {' | '.join(cells)} |")
    return lines
