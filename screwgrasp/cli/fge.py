"""``screwgrasp fge``: FGE of one trial, of a directory of trials on Dask, and a run's report.

Commands: ``eval`` (one cloud), ``run`` (a directory of trial files), ``report`` (of a run).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from models.names import DEFAULT_MODEL
from screwgrasp.cli.output import print_fields, print_json, reported_errors
from screwgrasp.cli.plan import (
    AxisOpt,
    CloudArg,
    CloudFilterOpt,
    EnvOpt,
    HintOpt,
    PointOpt,
    SegmentOpt,
    UpOpt,
    _params,
)

fge_app = typer.Typer(help="FGE: how close the network's grasps come to the SOCP optimum.", no_args_is_help=True)


@fge_app.command("eval")
def fge_eval(
    cloud: CloudArg,
    screw_axis: AxisOpt,
    screw_point: PointOpt,
    k: Annotated[int, typer.Option("--k", help="Network cells (10 simulated, 5 real clouds).")] = 10,
    m: Annotated[int, typer.Option("--m", help="SOCP cells (100 simulated, 50 real clouds).")] = 100,
    up: UpOpt = (0.0, 0.0, 1.0),
    env_contact: EnvOpt = None,
    cloud_filter: CloudFilterOpt = "robust",
    segment: SegmentOpt = "none",
    object_hint: HintOpt = None,
    grid_pitch: Annotated[float, typer.Option("--grid-pitch", help="Grid spacing, metres.")] = 0.01,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the random baseline.")] = 0,
    model: Annotated[str, typer.Option("--model", help="Shipped network to evaluate.")] = DEFAULT_MODEL,
    as_json: Annotated[bool, typer.Option("--json", help="Print the result as JSON.")] = False,
) -> None:
    """FGE and FGE@1 of one trial, with the random and centre baselines (DESIGN.md section 6)."""
    from screwmetric.geometry import load_cloud
    from service.convert import plan_params_to_domain, single_screw
    from service.planner.fge import fge_trial
    from service.planner.pipeline import network_scorer

    with reported_errors(as_json):
        params = _params(
            screw_axis, screw_point, up, env_contact, object_hint, cloud_filter, segment, grid_pitch=grid_pitch
        )
        task, options = plan_params_to_domain(params)
        points = load_cloud(cloud).points
        result = fge_trial(points, single_screw(task), options, k=k, m=m, seed=seed, network=network_scorer(model))
    payload = result.to_dict()
    if as_json:
        print_json(payload)
        return

    def fmt(v: float | None) -> str:
        return "-" if v is None else f"{v:.4f}"

    typer.echo(f"occupied cells {result.occupied_cells} ({result.infeasible_cells} infeasible), k = {k}, m = {m}")
    typer.echo(f"network: FGE {fmt(result.fge)}, FGE@1 {fmt(result.fge_at_1)}")
    for name, b in result.baselines.items():
        typer.echo(f"{name:>7}: FGE {fmt(b.fge)}, FGE@1 {fmt(b.fge_at_1)}")
    typer.echo(
        f"eta of the network's best {fmt(result.eta_best_network)} N m, SOCP best {fmt(result.eta_best_socp)} N m"
    )


@fge_app.command("run")
def fge_run(
    trials: Annotated[Path, typer.Argument(help="Directory of trial files (*.json, format screwgrasp.trial).")],
    out: Annotated[Path, typer.Option("--out", help="Output directory (results.jsonl, manifest.json).")],
    k: Annotated[int | None, typer.Option("--k", help="Network cells (default by source: 10 sim, 5 real).")] = None,
    m: Annotated[int | None, typer.Option("--m", help="SOCP cells (default by source: 100 sim, 50 real).")] = None,
    model: Annotated[str, typer.Option("--model", help="Shipped network to evaluate.")] = DEFAULT_MODEL,
    rerank: Annotated[
        int | None, typer.Option("--rerank", min=0, help="Exact re-rank cells for every trial (default: the trial's).")
    ] = None,
    scheduler: Annotated[
        str | None, typer.Option("--scheduler", help="Dask scheduler, tcp://host:8786 (default: a LocalCluster).")
    ] = None,
    workers: Annotated[int | None, typer.Option("--workers", min=1, help="LocalCluster worker processes.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the summary as JSON.")] = False,
) -> None:
    """Evaluate every trial of a directory on Dask; a rerun finishes what an earlier run left."""
    from service.worker.batch import run_batch

    with reported_errors(as_json):
        summary = run_batch(trials, out, k=k, m=m, model=model, rerank=rerank, scheduler=scheduler, workers=workers)
    if as_json:
        print_json(summary.to_dict())
        return
    print_fields(summary.to_dict(), digits=4)


@fge_app.command("report")
def fge_report(
    out: Annotated[Path, typer.Argument(help="A `screwgrasp fge run` output directory.")],
    title: Annotated[str, typer.Option("--title", help="Title of the histogram.")] = "FGE",
    as_json: Annotated[bool, typer.Option("--json", help="Print report.json instead of the Markdown.")] = False,
) -> None:
    """Write fge_histogram.png, report.md and report.json into OUT and print the tables."""
    from service.worker.report import build_report, to_markdown

    with reported_errors(as_json):
        report = build_report(out, title=title)
    if as_json:
        print_json(report.to_dict())
        return
    typer.echo(to_markdown(report))
    typer.echo(f"written: {out / 'report.md'}, {out / 'report.json'}, {report.histogram}")
