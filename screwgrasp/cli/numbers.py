"""``screwgrasp numbers``: run the measurements README.md quotes (docs/numbers.json) and render its figures."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from screwgrasp.cli.output import print_json
from screwgrasp.numbers.runner import NUMBERS, REPO

numbers_app = typer.Typer(
    help="make numbers: the measurements the README quotes, kept in docs/numbers.json, and its figures.",
    no_args_is_help=True,
)


@numbers_app.command("list")
def numbers_list(as_json: Annotated[bool, typer.Option("--json", help="Print the registry as JSON.")] = False) -> None:
    """The registry: each measurement's name, expected seconds and exact command lines."""
    from screwgrasp.numbers.entries import REGISTRY

    if as_json:
        print_json([{"name": m.name, "expected_s": m.expected_s, "commands": list(m.commands)} for m in REGISTRY])
        return
    for m in REGISTRY:
        typer.echo(f"{m.name} (about {m.expected_s:.0f} s):")
        for command in m.commands:
            typer.echo(f"  {command}")


@numbers_app.command("run")
def numbers_run(
    only: Annotated[
        list[str] | None, typer.Option("--only", help="Run these measurements only (repeatable); merge the rest.")
    ] = None,
    numbers: Annotated[Path, typer.Option("--numbers", help="The numbers file.")] = NUMBERS,
    as_json: Annotated[bool, typer.Option("--json", help="Print what ran as JSON.")] = False,
) -> None:
    """Run the measurements as subprocesses and merge their raw outputs into numbers.json (exit 1 if one failed)."""
    from tqdm import tqdm

    from screwgrasp.numbers.entries import REGISTRY, by_name
    from screwgrasp.numbers.measurement import CommandRun
    from screwgrasp.numbers.runner import Failure, run_all

    try:
        chosen = by_name(only or None)
    except KeyError as exc:
        raise typer.BadParameter(str(exc.args[0]), param_hint="--only") from None

    def said(name: str, outcome: list[CommandRun] | Failure) -> None:
        if isinstance(outcome, Failure):
            tqdm.write(f"{name}: FAILED ({outcome.command}): {outcome.reason}", file=sys.stderr)
        else:
            tqdm.write(f"{name}: {sum(run.wall_s for run in outcome):.0f} s", file=sys.stderr)

    doc, failures = run_all(chosen, numbers, registry_order=[m.name for m in REGISTRY], on_done=said)
    if as_json:
        ran = {m.name: doc["measurements"].get(m.name) for m in chosen}
        print_json(
            {
                "numbers": str(numbers),
                "measurements": ran,
                "failures": [{"name": f.name, "command": f.command, "reason": f.reason} for f in failures],
            }
        )
    else:
        typer.echo(f"{numbers}: {len(chosen) - len(failures)} of {len(chosen)} measurements written")
    if failures:
        raise typer.Exit(code=1)


@numbers_app.command("render")
def numbers_render(
    numbers: Annotated[Path, typer.Option("--numbers", help="The numbers file.")] = NUMBERS,
    readme: Annotated[Path, typer.Option("--readme", help="The README whose regions are rewritten.")] = REPO
    / "README.md",
    check: Annotated[bool, typer.Option("--check", help="Write nothing; exit 1 if a region differs.")] = False,
) -> None:
    """Rewrite the ``<!-- numbers:NAME -->`` regions of README.md and the docs from numbers.json alone."""
    from screwgrasp.numbers.readme import DOC_REGIONS, REGIONS, regions, render
    from screwgrasp.numbers.runner import load_numbers

    doc = load_numbers(numbers)
    files = [(readme, REGIONS)] + [(REPO / name, known) for name, known in DOC_REGIONS.items()]
    stale = []
    for path, known in files:
        text = path.read_text()
        try:
            new = render(text, doc, known)
        except (KeyError, ValueError) as exc:
            typer.echo(f"error: {path}: {exc.args[0]}", err=True)
            raise typer.Exit(code=2) from None
        old_regions, new_regions = regions(text), regions(new)
        changed = [name for name in new_regions if old_regions[name] != new_regions[name]]
        if check:
            if changed:
                stale.append(f"{path}: {', '.join(changed)}")
            continue
        if changed:
            path.write_text(new)
        typer.echo(f"{path}: {len(changed)} of {len(new_regions)} regions rewritten ({', '.join(changed) or 'none'})")
    if check:
        if stale:
            typer.echo(f"regions differ from {numbers}: {'; '.join(stale)}", err=True)
            raise typer.Exit(code=1)
        typer.echo(f"every region matches {numbers}")
