"""What one measurement is: the command lines a person reruns, how to read their output, its README text.

A measurement runs one or more command lines, exactly as README.md shows them. Each command's
output is read into plain JSON (its *raw* output: the ``--json`` document, or what its output
files say) and kept in docs/numbers.json, so that the README's text is written from that file
alone (:mod:`screwgrasp.numbers.readme`).
"""

from __future__ import annotations

import csv
import json
import re
import shlex
import sys
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: Reads a finished command's raw output: ``(stdout, directory it ran in) -> plain JSON``.
Reader = Callable[[str, Path], Any]


@dataclass(frozen=True)
class CommandRun:
    """One command of a measurement, run once.

    Attributes:
        command: The command line as README.md shows it.
        wall_s: Wall time of the command, seconds (interpreter start-up included).
        raw: What :attr:`Measurement.read` made of its output.
    """

    command: str
    wall_s: float
    raw: Any

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (numbers.json)."""
        return {"command": self.command, "wall_s": self.wall_s, "raw": self.raw}

    @staticmethod
    def from_dict(doc: Mapping[str, Any]) -> CommandRun:
        """The inverse of :meth:`to_dict`."""
        return CommandRun(str(doc["command"]), float(doc["wall_s"]), doc["raw"])


def runs_of(doc: Mapping[str, Any], name: str) -> list[CommandRun]:
    """The runs of measurement ``name`` stored in the numbers document ``doc`` (docs/numbers.json).

    Raises:
        KeyError: numbers.json has no entry for it.
    """
    try:
        entry = doc["measurements"][name]
    except KeyError:
        raise KeyError(f"docs/numbers.json has no {name!r}; run `screwgrasp numbers run --only {name}`") from None
    return [CommandRun.from_dict(run) for run in entry["runs"]]


def read_json(stdout: str, cwd: Path) -> Any:
    """The JSON document a ``--json`` command printed: its last line that opens a JSON object or array.

    Lines before it are tolerated: PyBullet's C extension prints its build date to stdout on import.

    Raises:
        ValueError: no line of ``stdout`` holds a JSON document.
    """
    for line in reversed(stdout.splitlines()):
        if line.lstrip().startswith(("{", "[")):
            return json.loads(line)
    raise ValueError("the command printed no JSON document")


def read_study(stdout: str, cwd: Path) -> Any:
    """``sim run --json`` / ``demo --json`` without its per-trial lists (they stay in the run's ``--out``).

    Drops ``summary.records``, ``summary.by_object`` and ``report.groups`` (one entry per trial or
    per object: what the README quotes is per task and overall).
    """
    doc = read_json(stdout, cwd)
    summary = {k: v for k, v in doc["summary"].items() if k not in ("records", "by_object")}
    report = doc.get("report")
    if report is not None:
        report = {k: v for k, v in report.items() if k != "groups"}
    return {**doc, "summary": summary, "report": report}


def read_fge_run(stdout: str, cwd: Path) -> Any:
    """``fge run --json``'s summary with FGE@1 of its ``out``: overall, per object, per scorer.

    Adds ``fge_at_1_fraction_ge_0_9`` (the network's, over the scored trials), ``objects``
    (``{object: that fraction}``) and ``scorers`` (``{network|socp: trials}``), from
    :func:`~service.worker.report.build_report` of the run's output directory.
    """
    from service.worker.report import build_report

    doc = read_json(stdout, cwd)
    report = build_report(cwd / doc["out"], plot=False)
    at_1 = report.overall.scores["network"]["fge_at_1"]
    objects = {g.object: g.scores["network"]["fge_at_1"].fraction_ge_0_9 for g in report.objects}
    scorers = {
        g.object.removeprefix("scorer: "): g.trials for g in report.size_classes if g.object.startswith("scorer")
    }
    return {**doc, "fge_at_1_fraction_ge_0_9": at_1.fraction_ge_0_9, "objects": objects, "scorers": scorers}


def _number(text: str) -> float | str:
    try:
        return float(text)
    except ValueError:
        return text


def read_locust_csv(path: str, cpu: str | None = None) -> Reader:
    """A reader of the ``Aggregated`` row of a locust ``--csv`` stats file at ``path`` (relative to the run).

    ``cpu``: a JSON file the run wrote beside it (``bench/load_test.sh``: the load generator's CPU
    seconds and share of the cores), merged in under ``load_generator``.
    """

    def read(stdout: str, cwd: Path) -> Any:
        with (cwd / path).open(newline="") as handle:
            rows = list(csv.DictReader(handle))
        for row in rows:
            if row.get("Name") == "Aggregated":
                out = {key: _number(value) for key, value in row.items() if key}
                if cpu is not None:
                    out["load_generator"] = json.loads((cwd / cpu).read_text())
                return out
        raise ValueError(f"{path} has no Aggregated row")

    return read


def read_junit(path: str) -> Reader:
    """A reader of a pytest ``--junitxml`` file at ``path``: counts, pytest's time, the failing and the slowest test."""

    def read(stdout: str, cwd: Path) -> Any:
        root = ET.parse(cwd / path).getroot()
        suites = [root] if root.tag == "testsuite" else list(root.iter("testsuite"))
        counts = {key: sum(int(s.get(key, 0)) for s in suites) for key in ("tests", "failures", "errors", "skipped")}
        failing = [
            f"{case.get('classname')}::{case.get('name')}"
            for case in root.iter("testcase")
            if case.find("failure") is not None or case.find("error") is not None
        ]
        times = {
            f"{case.get('classname')}::{case.get('name')}": float(case.get("time", 0)) for case in root.iter("testcase")
        }
        slowest = max(times, key=times.__getitem__) if times else None
        return {
            **counts,
            "passed": counts["tests"] - counts["failures"] - counts["errors"] - counts["skipped"],
            "time_s": sum(float(s.get("time", 0)) for s in suites),
            "failing": failing,
            "slowest": slowest,
            "slowest_s": times[slowest] if slowest else None,
        }

    return read


#: The size line of scripts/check_client_install.sh (du -sh sizes, powers of 1024).
_CLIENT_SIZES = re.compile(r"site-packages (\S+) \(with pip (\S+)\); screwgrasp_client (\S+)")


def read_client_check(stdout: str, cwd: Path) -> Any:
    """``make client-check``: whether the imports check passed and the installed sizes it printed.

    Raises:
        ValueError: the script's size line or its import check is missing.
    """
    sizes = _CLIENT_SIZES.search(stdout)
    if sizes is None or "client-check: imports ok" not in stdout:
        raise ValueError("make client-check printed no size line or no import check")
    return {"imports_ok": True, "site_packages": sizes[1], "pip": sizes[2], "screwgrasp_client": sizes[3]}


def argv(command: str) -> list[str]:
    """The argument vector that runs a README command line with this interpreter.

    ``screwgrasp …`` becomes ``python -m screwgrasp …`` and ``.venv/bin/python …`` this
    interpreter; a ``*.sh`` script runs under bash; anything else (``make …``) runs as written.
    """
    words = shlex.split(command)
    head, rest = words[0], words[1:]
    if head == "screwgrasp":
        return [sys.executable, "-m", "screwgrasp", *rest]
    if head == ".venv/bin/python":
        return [sys.executable, *rest]
    if head.endswith(".sh"):
        return ["bash", head, *rest]
    return words


@dataclass(frozen=True)
class Measurement:
    """One entry of the registry.

    Attributes:
        name: Its key in numbers.json and in ``--only``.
        what: What it measures (the first column of the README's table), Markdown.
        commands: The command lines, exactly as README.md shows them; run from the repository root.
        expected_s: About how long all its commands take on the 2-core machine, seconds.
        result: Its README text from its runs (one :class:`CommandRun` per command, in order).
        read: Reads each command's raw output (default: its ``--json`` document).
        fresh: Paths (relative to the repository root) removed before it runs: resumable outputs
            and output files a reader reads, so that a stale one is never read.
        files: Input files ``{name: text}``; with them the commands run in a temporary folder
            holding those files instead of the repository root.
        ok_returncodes: Exit statuses that still give a reading (pytest exits 1 when a test fails).
        row: Whether it is a row of the README's "Measured" table (else another region quotes it).
    """

    name: str
    what: str
    commands: tuple[str, ...]
    expected_s: float
    result: Callable[[Sequence[CommandRun]], str]
    read: Reader = read_json
    fresh: tuple[str, ...] = ()
    files: Mapping[str, str] = field(default_factory=dict)
    ok_returncodes: tuple[int, ...] = (0,)
    row: bool = True


def markdown_table(head: Sequence[str], align: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """A Markdown table's lines: the head, the alignment row, one line per row."""
    lines = [f"| {' | '.join(head)} |", f"| {' | '.join(align)} |"]
    return lines + [f"| {' | '.join(row)} |" for row in rows]


def room_above(best: int, n: int) -> float:
    """The most points any arm can stand above a baseline that succeeded ``best`` times in ``n``.

    An arm that succeeds in every trial stands ``100 (n - best) / n`` points above it, so a bar of
    +20 points is out of reach of any grasp once the baseline succeeds in more than 80 % of the trials.
    """
    return 100.0 * (n - best) / n if n else 0.0


def span(values: Iterable[float], digits: int = 2) -> str:
    """``lo–hi`` of ``values`` to ``digits`` decimals, or one value when both ends print the same."""
    items = sorted(values)
    lo, hi = f"{items[0]:.{digits}f}", f"{items[-1]:.{digits}f}"
    return lo if lo == hi else f"{lo}–{hi}"


def percent(fraction: float) -> str:
    """A fraction as ``53.8 %``."""
    return f"{100 * fraction:.1f} %"
