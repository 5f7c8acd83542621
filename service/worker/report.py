"""``screwgrasp fge report``: histograms and tables of a batch's FGE (DESIGN.md section 6).

Every score is reported with the two baselines of the same trials (a random ranking and the grasp
nearest the box centre), because FGE alone is lenient. Trials without FGE (every pair infeasible)
and failed trials are counted apart, never folded into the scores.
"""

from __future__ import annotations

import json
import statistics
from collections import defaultdict
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from screwmetric.errors import InvalidInputError
from service.worker.batch import read_results

RANKINGS = ("network", "random", "centre")
GOOD = 0.9
#: Size classes of a trial's box, by its short horizontal side (the jaw side) and the other two,
#: metres: the edges of the v2 network's training data (jaw side from 20 mm, the others from
#: 40 mm, models/data/chunks.py), where issue #12 found its blind spots.
THIN_JAW = 0.02
SHORT_SIDE = 0.04
SIZE_CLASSES = ("jaw < 20 mm", "a side < 40 mm", "regular", "unknown")


def size_class(box_extents: Iterable[float] | None) -> str:
    """The size class of a box ``(long horizontal, short horizontal, up)``, metres (:data:`SIZE_CLASSES`)."""
    if box_extents is None:
        return "unknown"
    long_side, jaw, height = (float(v) for v in box_extents)
    if jaw < THIN_JAW:
        return "jaw < 20 mm"
    if min(long_side, height) < SHORT_SIDE:
        return "a side < 40 mm"
    return "regular"


@dataclass(frozen=True)
class ScoreSummary:
    """One score of one ranking over a group of trials.

    Attributes:
        median: Median over the trials with a value (None when none has).
        mean: Mean over the same trials.
        fraction_ge_0_9: Fraction of those trials at 0.9 or above.
    """

    median: float | None
    mean: float | None
    fraction_ge_0_9: float | None


@dataclass(frozen=True)
class GroupSummary:
    """The scores of one group of trials (an object and task, or all).

    Attributes:
        object: Object name (``all`` for the whole batch).
        task: Task name (``all`` for every task).
        trials: Result rows in the group.
        scored: Trials with an FGE.
        no_fge: Trials whose pairs are all infeasible.
        failed: Trials that could not be evaluated (bad input).
        scores: ``{ranking: {"fge": ScoreSummary, "fge_at_1": ScoreSummary}}`` for network, random, centre.
        success_rate: Fraction of trials whose ``meta.success`` is true, when the trials record it.
    """

    object: str
    task: str
    trials: int
    scored: int
    no_fge: int
    failed: int
    scores: dict[str, dict[str, ScoreSummary]]
    success_rate: float | None


@dataclass(frozen=True)
class Report:
    """A batch's report.

    Attributes:
        overall: The whole batch.
        groups: One summary per (object, task), sorted by name.
        tasks: One summary per task over every object.
        objects: One summary per object over every task (``task`` is ``all``).
        size_classes: One summary per size class of the plan's box (:func:`size_class`; in
            ``object``), and one per scorer (``scorer: network`` / ``scorer: socp``).
        histogram: Path of the histogram PNG (None when not drawn).
    """

    overall: GroupSummary
    groups: list[GroupSummary]
    tasks: list[GroupSummary]
    objects: list[GroupSummary]
    size_classes: list[GroupSummary]
    histogram: str | None

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (``report.json``)."""
        return asdict(self)


def _values(rows: Iterable[dict[str, Any]], ranking: str, key: str) -> list[float]:
    out = []
    for row in rows:
        result = row.get("result") or {}
        source = result if ranking == "network" else (result.get("baselines") or {}).get(ranking) or {}
        value = source.get(key)
        if value is not None:
            out.append(float(value))
    return out


def _score(values: list[float]) -> ScoreSummary:
    if not values:
        return ScoreSummary(None, None, None)
    return ScoreSummary(
        statistics.median(values), statistics.fmean(values), sum(v >= GOOD for v in values) / len(values)
    )


def summarise(rows: list[dict[str, Any]], object_name: str = "all", task: str = "all") -> GroupSummary:
    """The summary of a group of result rows."""
    ok = [r for r in rows if r.get("status") == "ok"]
    scored = [r for r in ok if r["result"]["fge"] is not None]
    successes = [bool(r["meta"]["success"]) for r in rows if isinstance(r.get("meta"), dict) and "success" in r["meta"]]
    return GroupSummary(
        object=object_name,
        task=task,
        trials=len(rows),
        scored=len(scored),
        no_fge=len(ok) - len(scored),
        failed=len(rows) - len(ok),
        scores={rk: {key: _score(_values(scored, rk, key)) for key in ("fge", "fge_at_1")} for rk in RANKINGS},
        success_rate=sum(successes) / len(successes) if successes else None,
    )


def plot_histograms(rows: list[dict[str, Any]], path: Path, title: str = "FGE") -> Path:
    """Draw FGE and FGE@1 histograms (10 bins over [0, 1]) with the baselines overlaid as outlines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scored = [r for r in rows if r.get("status") == "ok" and r["result"]["fge"] is not None]
    bins = [i / 10 for i in range(11)]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), dpi=110, sharey=True)
    styles = {
        "network": {"color": "tab:blue", "alpha": 0.8},
        "random": {"color": "tab:gray"},
        "centre": {"color": "tab:orange"},
    }
    for ax, key, label in zip(axes, ("fge", "fge_at_1"), ("FGE", "FGE@1"), strict=True):
        for ranking in RANKINGS:
            values = _values(scored, ranking, key)
            if not values:
                continue
            name = "screwgrasp (network)" if ranking == "network" else f"{ranking} baseline"
            if ranking == "network":
                ax.hist(values, bins=bins, label=name, **styles[ranking])  # type: ignore[arg-type]
            else:
                ax.hist(values, bins=bins, histtype="step", linewidth=2, label=name, **styles[ranking])  # type: ignore[arg-type]
        ax.set_xlabel(label)
        ax.set_xlim(0, 1)
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("trials")
    axes[0].legend(loc="upper left")
    fig.suptitle(f"{title}: {len(scored)} trials")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def _fmt(value: float | None) -> str:
    return "–" if value is None else f"{value:.3f}"


def _md_rows(groups: list[GroupSummary]) -> list[str]:
    lines = [
        "| object | task | trials | scored | FGE median | FGE ≥ 0.9 | FGE@1 median | FGE@1 ≥ 0.9 "
        "| random FGE / FGE@1 | centre FGE / FGE@1 | success |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for g in groups:
        net, rnd, ctr = g.scores["network"], g.scores["random"], g.scores["centre"]
        lines.append(
            f"| {g.object} | {g.task} | {g.trials} | {g.scored} | {_fmt(net['fge'].median)} "
            f"| {_fmt(net['fge'].fraction_ge_0_9)} | {_fmt(net['fge_at_1'].median)} "
            f"| {_fmt(net['fge_at_1'].fraction_ge_0_9)} | {_fmt(rnd['fge'].median)} / {_fmt(rnd['fge_at_1'].median)} "
            f"| {_fmt(ctr['fge'].median)} / {_fmt(ctr['fge_at_1'].median)} | {_fmt(g.success_rate)} |"
        )
    return lines


def _ranking_rows(groups: list[GroupSummary]) -> list[str]:
    lines = [
        "| task | ranking | FGE median | FGE ≥ 0.9 | FGE@1 median | FGE@1 ≥ 0.9 |",
        "| --- | --- | ---: | ---: | ---: | ---: |",
    ]
    for g in groups:
        for ranking in RANKINGS:
            sc = g.scores[ranking]
            lines.append(
                f"| {g.task} | {ranking} | {_fmt(sc['fge'].median)} | {_fmt(sc['fge'].fraction_ge_0_9)} "
                f"| {_fmt(sc['fge_at_1'].median)} | {_fmt(sc['fge_at_1'].fraction_ge_0_9)} |"
            )
    return lines


def to_markdown(report: Report) -> str:
    """The report as Markdown: overall, per task, per object and task (medians and fractions ≥ 0.9)."""
    o = report.overall
    lines = [
        "# FGE report",
        "",
        f"{o.trials} trials: {o.scored} scored, {o.no_fge} without FGE (every pair infeasible), {o.failed} failed.",
        "",
    ]
    if report.histogram:
        lines += [f"![FGE histogram]({Path(report.histogram).name})", ""]
    lines += ["## Overall", "", *_md_rows([o]), "", "## By task", "", *_md_rows(report.tasks), ""]
    lines += ["## The network against both baselines, by task", "", *_ranking_rows([o, *report.tasks]), ""]
    lines += ["## By object (every task)", "", *_md_rows(report.objects), ""]
    lines += ["## By size class of the box, and by scorer", "", *_md_rows(report.size_classes), ""]
    lines += ["## By object and task", "", *_md_rows(report.groups), ""]
    return "\n".join(lines)


def build_report(out: str | Path, *, plot: bool = True, title: str = "FGE") -> Report:
    """Summarise ``OUT/results.jsonl`` and write ``report.json``, ``report.md`` and ``fge_histogram.png``.

    Args:
        out: A ``screwgrasp fge run`` output directory.
        plot: Draw the histogram PNG.
        title: Title of the figure.

    Raises:
        InvalidInputError: ``out`` holds no results.
    """
    out_dir = Path(out)
    rows = read_results(out_dir)
    if not rows:
        raise InvalidInputError(f"{out_dir} holds no results; run `screwgrasp fge run` first", field="out")
    by_group: dict[tuple[str, str], list[dict[str, Any]]] = defaultdict(list)
    by_task: dict[str, list[dict[str, Any]]] = defaultdict(list)
    by_object: dict[str, list[dict[str, Any]]] = defaultdict(list)
    by_size: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for row in rows:
        result = row.get("result") or {}
        by_group[(str(row.get("object", "unknown")), str(row.get("task", "unknown")))].append(row)
        by_task[str(row.get("task", "unknown"))].append(row)
        by_object[str(row.get("object", "unknown"))].append(row)
        by_size[size_class(result.get("box_extents"))].append(row)
        by_size[f"scorer: {result.get('scorer', 'network')}"].append(row)
    size_order = [*SIZE_CLASSES, "scorer: network", "scorer: socp"]
    histogram = str(plot_histograms(rows, out_dir / "fge_histogram.png", title)) if plot else None
    report = Report(
        overall=summarise(rows),
        groups=[summarise(r, o, t) for (o, t), r in sorted(by_group.items())],
        tasks=[summarise(r, "all", t) for t, r in sorted(by_task.items())],
        objects=[summarise(r, o, "all") for o, r in sorted(by_object.items())],
        size_classes=[summarise(by_size[c], c, "all") for c in size_order if c in by_size],
        histogram=histogram,
    )
    (out_dir / "report.json").write_text(json.dumps(report.to_dict(), indent=2) + "\n")
    (out_dir / "report.md").write_text(to_markdown(report))
    return report
