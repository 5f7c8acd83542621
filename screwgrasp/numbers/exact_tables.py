"""The exact re-rank's cost and benefit (docs/planner.md), and the registry entries that measure it.

Benefit: ``screwgrasp fge run`` of the 400-trial protocol's trials (``make numbers``' study-400,
seed 0) with ``--rerank K``: FGE@1 of the plan's top cell, overall and per object. Cost:
``screwgrasp bench plan --rerank K``: the plan's ``rerank`` stage and its p50 at 20,000 points.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from screwgrasp.numbers.measurement import CommandRun, Measurement, read_fge_run, runs_of

#: The re-rank sizes measured (0: the network's order alone).
RERANK_KS = (0, 4, 8, 16, 32)
#: FGE@1 at or above 0.9 on at least this fraction of an object's trials counts it as served (issue #12).
OBJECT_BAR = 0.8


def _fge_command(k: int) -> str:
    return (
        f"screwgrasp fge run out/numbers/study-400/trials --out out/numbers/rerank-{k} --rerank {k} --workers 2 --json"
    )


def _cost_command(k: int) -> str:
    return f"screwgrasp bench plan --points 20000 --noise 0.001 --outliers 0.02 --rerank {k} --json"


def _fge_line(runs: Sequence[CommandRun]) -> str:
    return ", ".join(
        f"k = {k}: {100 * run.raw['fge_at_1_fraction_ge_0_9']:.1f} %" for k, run in zip(RERANK_KS, runs, strict=True)
    )


def _cost_line(runs: Sequence[CommandRun]) -> str:
    return ", ".join(
        f"k = {k}: {run.raw['stages_ms'].get('rerank', 0.0):.1f} ms" for k, run in zip(RERANK_KS, runs, strict=True)
    )


#: The registry's entries (after study-400, whose trials the first reads).
MEASUREMENTS = (
    Measurement(
        "rerank-fge",
        "exact re-rank: FGE@1 ≥ 0.9 of the 400-trial protocol's trials against k (seed 0)",
        tuple(_fge_command(k) for k in RERANK_KS),
        250,
        _fge_line,
        read=read_fge_run,
        fresh=tuple(f"out/numbers/rerank-{k}" for k in RERANK_KS),
        row=False,
    ),
    Measurement(
        "rerank-cost",
        "exact re-rank: the plan's rerank stage against k (20,000 points)",
        tuple(_cost_command(k) for k in RERANK_KS),
        40,
        _cost_line,
        row=False,
    ),
)


def rerank_table(doc: Mapping[str, Any]) -> str:
    """docs/planner.md's table: per k, FGE@1 ≥ 0.9 overall, the objects served, the worst, the cost."""
    fge, cost = runs_of(doc, "rerank-fge"), runs_of(doc, "rerank-cost")
    lines = [
        "| k (`rerank`) | FGE@1 ≥ 0.9 | FGE@1 median | objects with FGE@1 ≥ 0.9 on ≥ 80 % of their trials "
        "| worst objects | `rerank` stage (ms) | plan p50 (ms) |",
        "| ---: | ---: | ---: | ---: | --- | ---: | ---: |",
    ]
    for k, run, timed in zip(RERANK_KS, fge, cost, strict=True):
        raw, bench = run.raw, timed.raw
        objects = {name: share for name, share in raw["objects"].items() if share is not None}
        served = sum(share >= OBJECT_BAR for share in objects.values())
        worst = ", ".join(
            f"{name} {100 * share:.0f} %" for name, share in sorted(objects.items(), key=lambda o: o[1])[:3]
        )
        lines.append(
            f"| {k} | {100 * raw['fge_at_1_fraction_ge_0_9']:.1f} % | {raw['fge_at_1_median']:.3f} | "
            f"{served} of {len(objects)} | {worst} | {bench['stages_ms'].get('rerank', 0.0):.2f} "
            f"| {bench['p50_ms']:.1f} |"
        )
    scorers = fge[0].raw.get("scorers", {})
    lines += [
        "",
        f"Trials scored by the exact SOCP (outside the network's training envelope): {scorers.get('socp', 0)} of "
        f"{sum(scorers.values())}, the same at every k.",
    ]
    return "\n".join(lines)
