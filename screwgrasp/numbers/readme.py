"""Rewrite the marked regions of README.md and the docs from docs/numbers.json; the prose stays hand-written.

A region is ``<!-- numbers:NAME -->…<!-- /numbers -->``, inline (a figure inside a sentence or
a table cell) or a block (``measured``: the machine line and the "Measured" table). Only the text
between the markers is rewritten. The table shows the commands numbers.json says were run, which
a test holds to the registry's. This module holds README.md's own regions (:data:`REGIONS`) and
the machinery (:func:`regions`, :func:`render`); the docs' regions are
:mod:`screwgrasp.numbers.doc_tables`' (:data:`DOC_REGIONS`, re-exported here).
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Mapping
from typing import Any

from screwgrasp.numbers.doc_tables import DOC_BLOCKS
from screwgrasp.numbers.doc_tables import DOC_REGIONS as DOC_REGIONS
from screwgrasp.numbers.entries import REGISTRY, by_name
from screwgrasp.numbers.measurement import runs_of

#: One marked region: its name and the text between the markers.
REGION = re.compile(r"<!-- numbers:(?P<name>[a-z0-9-]+) -->(?P<body>.*?)<!-- /numbers -->", re.DOTALL)
OPEN, CLOSE = "<!-- numbers:", "<!-- /numbers -->"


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
    raw = runs_of(doc, "plan")[0].raw
    p50, rerank = float(raw["p50_ms"]), float(raw.get("stages_ms", {}).get("rerank", 0.0))
    text = f"plan latency {p50:.1f} ms" + (f" ({rerank:.1f} ms of it the exact re-rank of #12)" if rerank else "")
    return text + (", within the 8 ms asked" if p50 <= 8 else ", not the 8 ms asked")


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
#: The regions that are blocks (a paragraph of their own): README's table and the docs' tables.
BLOCKS = frozenset({"measured"}) | DOC_BLOCKS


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
