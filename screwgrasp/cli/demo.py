"""``screwgrasp demo``: the simulated end-to-end study on embedded defaults.

The demo runs the service, the PyBullet harness and the FGE worker together (issue #7). Until
those parts exist the command says so plainly and exits with status 1, printing no results.
"""

from __future__ import annotations

import typer

#: The parts the demo runs, in pipeline order, and whether each is built.
DEMO_PARTS = (
    ("geometry and the SOCP metric", True),
    ("training data and the metric network", True),
    ("planner (region, poses, FGE)", True),
    ("HTTP + gRPC service and client", True),
    ("FGE worker on Dask", False),
    ("PyBullet harness and the study", False),
)


def demo() -> None:
    """Run the simulated end-to-end demo (not built yet: prints what is missing, exits 1)."""
    typer.echo("screwgrasp demo is not built yet; it needs these parts, in order:", err=True)
    for name, built in DEMO_PARTS:
        typer.echo(f"  [{'x' if built else ' '}] {name}", err=True)
    typer.echo(
        "What works today: `screwgrasp plan`, `fge eval`, `metric`, `datagen`, `train`, "
        "`model info|eval`, `bench socp|network|plan`, `cloud info` (README.md).",
        err=True,
    )
    raise typer.Exit(code=1)
