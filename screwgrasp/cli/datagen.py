"""``screwgrasp datagen``: training data for the metric network, on Dask."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from screwgrasp.cli.output import print_json, reported_errors


def datagen(
    family: Annotated[str, typer.Option("--family", help="v1 (the paper's pivots) or v2 (every screw family).")],
    out: Annotated[Path, typer.Option("--out", help="Output directory of Parquet chunks (resumable).")],
    scheduler: Annotated[
        str | None, typer.Option("--scheduler", help="Dask scheduler address, e.g. tcp://host:8786.")
    ] = None,
    workers: Annotated[int | None, typer.Option("--workers", min=1, help="LocalCluster worker processes.")] = None,
    seed: Annotated[int, typer.Option("--seed", help="Dataset seed.")] = 0,
    cuboids: Annotated[int | None, typer.Option("--cuboids", min=1, help="Cuboids (default 144 v1, 200 v2).")] = None,
    draws: Annotated[int | None, typer.Option("--draws", min=1, help="Friction draws (default 50 v1, 10 v2).")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the summary as JSON.")] = False,
) -> None:
    """Generate labelled contact pairs (one Dask task per cuboid, one Parquet file per chunk)."""
    from models.data.generate import generate_dataset

    with reported_errors(as_json):
        summary = generate_dataset(
            family, out, cuboids=cuboids, draws=draws, seed=seed, scheduler=scheduler, workers=workers
        )
    if as_json:
        print_json(summary.to_dict())
        return
    typer.echo(
        f"{summary.family}: {summary.points} points in {summary.cuboids} cuboids "
        f"({summary.generated} generated, {summary.skipped} already there) -> {summary.out}"
    )
    typer.echo(
        f"{summary.solves} solves in {summary.wall_s:.1f} s ({summary.solves_per_s:.0f} solves/s on "
        f"{summary.workers} workers), {100 * summary.infeasible_fraction:.1f} % infeasible"
    )
