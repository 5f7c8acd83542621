"""Run the registry's measurements as subprocesses and merge their raw outputs into docs/numbers.json.

Every measurement records the commit, the date and the machine it ran on, beside its runs; a
subset (``--only``) replaces its own entries and keeps the others. Each command's stderr goes to
``out/numbers/logs/NAME.log`` (its stdout is what the reader reads); numbers.json is written once
at the end, so that a run that stops halfway leaves the committed file as it was.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import subprocess
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any

from screwgrasp.numbers.measurement import CommandRun, Measurement, argv

#: The repository's root (the commands' working directory).
REPO = Path(__file__).resolve().parents[2]
#: Where the numbers live.
NUMBERS = REPO / "docs" / "numbers.json"
#: Where each measurement's stderr goes.
LOGS = REPO / "out" / "numbers" / "logs"
#: Said in numbers.json and under the README's table.
NOTE = (
    "Written by `make numbers` (screwgrasp numbers run, then render). Timings are medians of the "
    "benchmarks' own repeats, measured once on a shared 2-core machine on which other jobs ran: "
    "expect them to move by tens of percent between runs."
)


@dataclass(frozen=True)
class Failure:
    """A measurement that gave no reading.

    Attributes:
        name: The measurement.
        command: The command line that failed.
        reason: Exit status or the reader's error, and the tail of its stderr.
    """

    name: str
    command: str
    reason: str


def machine() -> dict[str, Any]:
    """CPU model, core count, memory, OS, Python and torch versions of this machine."""
    cpu = platform.processor() or platform.machine()
    memory_gib = None
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                memory_gib = round(int(line.split()[1]) / 2**20, 1)
    except OSError:
        pass
    try:
        torch = metadata.version("torch")
    except metadata.PackageNotFoundError:
        torch = None
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "memory_gib": memory_gib,
        "os": platform.platform(),
        "python": platform.python_version(),
        "torch": torch,
    }


def git_state(root: Path = REPO) -> dict[str, Any]:
    """``{"commit", "dirty"}`` of the working tree (dirty: uncommitted changes to tracked or new files)."""

    def git(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=root, capture_output=True, text=True, check=True).stdout.strip()

    try:
        return {"commit": git("rev-parse", "HEAD"), "dirty": bool(git("status", "--porcelain"))}
    except (OSError, subprocess.CalledProcessError):
        return {"commit": None, "dirty": None}


def _tail(path: Path, lines: int = 15) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])
    except OSError:
        return ""


def _remove(path: Path) -> None:
    if path.is_dir():
        shutil.rmtree(path)
    elif path.exists():
        path.unlink()


def run_measurement(m: Measurement, root: Path = REPO, logs: Path = LOGS) -> list[CommandRun] | Failure:
    """Run every command of ``m`` (after removing its ``fresh`` paths) and read each one's output."""
    for rel in m.fresh:
        _remove(root / rel)
    logs.mkdir(parents=True, exist_ok=True)
    log = logs / f"{m.name}.log"
    runs = []
    with tempfile.TemporaryDirectory(prefix=f"screwgrasp-numbers-{m.name}-") as tmp:
        cwd = root
        if m.files:
            cwd = Path(tmp)
            for name, text in m.files.items():
                (cwd / name).write_text(text)
        for i, command in enumerate(m.commands):
            start = time.perf_counter()
            with log.open("w" if i == 0 else "a") as err:
                err.write(f"$ {command}\n")
                err.flush()
                proc = subprocess.run(argv(command), cwd=cwd, stdout=subprocess.PIPE, stderr=err, text=True)
            wall = time.perf_counter() - start
            if proc.returncode not in m.ok_returncodes:
                return Failure(m.name, command, f"exit status {proc.returncode}; {log}:\n{_tail(log)}")
            try:
                raw = m.read(proc.stdout, cwd)
            except (ValueError, KeyError, OSError) as exc:
                return Failure(m.name, command, f"could not read its output: {exc}; {log}:\n{_tail(log)}")
            runs.append(CommandRun(command, wall, raw))
    return runs


def entry(m: Measurement, runs: Sequence[CommandRun], state: dict[str, Any], host: dict[str, Any]) -> dict[str, Any]:
    """The numbers.json entry of one measurement."""
    return {
        **state,
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": host,
        "files": dict(m.files),
        "runs": [run.to_dict() for run in runs],
    }


def load_numbers(path: Path = NUMBERS) -> dict[str, Any]:
    """numbers.json as a dict (an empty document when the file is missing)."""
    if not path.exists():
        return {"measurements": {}}
    doc: dict[str, Any] = json.loads(path.read_text())
    return doc


def run_all(
    measurements: Sequence[Measurement],
    path: Path = NUMBERS,
    *,
    root: Path = REPO,
    logs: Path = LOGS,
    registry_order: Sequence[str] | None = None,
    progress: bool = True,
    on_done: Callable[[str, list[CommandRun] | Failure], None] | None = None,
) -> tuple[dict[str, Any], list[Failure]]:
    """Run ``measurements`` in order, merge them into the document at ``path`` and write it.

    Args:
        measurements: What to run.
        path: numbers.json; its entries for other measurements are kept.
        root: The commands' working directory.
        logs: Folder of the commands' stderr.
        registry_order: Names in the order the file lists them (default: ``measurements``'
            order, then the file's others).
        progress: A tqdm bar over the measurements, advanced by their expected seconds.
        on_done: Called with each measurement's name and outcome.

    Returns:
        The written document and the measurements that failed (their old entries kept).
    """
    from tqdm import tqdm

    doc = load_numbers(path)
    kept: dict[str, Any] = dict(doc.get("measurements", {}))
    state, host = git_state(root), machine()
    failures: list[Failure] = []
    bar = tqdm(total=round(sum(m.expected_s for m in measurements)), unit="s", disable=not progress)
    try:
        for m in measurements:
            bar.set_description(m.name)
            outcome = run_measurement(m, root, logs)
            if isinstance(outcome, Failure):
                failures.append(outcome)
            else:
                kept[m.name] = entry(m, outcome, state, host)
            if on_done is not None:
                on_done(m.name, outcome)
            bar.update(round(m.expected_s))
    finally:
        bar.close()
    order = list(registry_order or [m.name for m in measurements])
    order += [name for name in kept if name not in order]
    written = {
        "note": NOTE,
        **state,
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": host,
        "measurements": {name: kept[name] for name in order if name in kept},
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(written, indent=1, ensure_ascii=False) + "\n")
    return written, failures
