"""``screwgrasp bench``: measured numbers, printed as a table or as JSON."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from models.names import DEFAULT_MODEL
from screwgrasp.cli.output import print_fields, print_json, progress_bar
from service.settings import DEFAULT_TORCH_THREADS

bench_app = typer.Typer(help="Benchmarks that print measured numbers.", no_args_is_help=True)


@bench_app.command("socp")
def bench_socp(
    n: Annotated[int, typer.Option("--n", min=1, help="Number of random instances.")] = 200,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the instances.")] = 0,
    as_json: Annotated[bool, typer.Option("--json", help="Print the numbers as JSON.")] = False,
) -> None:
    """Time the fast conic path against the cvxpy reference on the same random instances."""
    from screwgrasp.benchmarks.socp import run_socp_benchmark

    with progress_bar(n, "cvxpy reference") as advance:
        result = run_socp_benchmark(n=n, seed=seed, progress=advance)
    if as_json:
        print_json(result.to_dict())
        return
    print_fields(result.to_dict(), digits=6)


@bench_app.command("network")
def bench_network(
    pairs: Annotated[int, typer.Option("--pairs", min=1, help="Contact pairs per call.")] = 1000,
    model: Annotated[str, typer.Option("--model", help="Shipped model name.")] = DEFAULT_MODEL,
    repeats: Annotated[int, typer.Option("--repeats", min=10, help="Timed calls.")] = 300,
    threads: Annotated[int | None, typer.Option("--threads", min=1, help="torch intra-op threads.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the numbers as JSON.")] = False,
) -> None:
    """Time the metric network's inference on a batch of contact pairs (median over repeats)."""
    import torch

    from screwgrasp.benchmarks.network import run_network_benchmark
    from screwgrasp.cli.output import reported_errors

    if threads:
        torch.set_num_threads(threads)
    with reported_errors(as_json):
        result = run_network_benchmark(model=model, pairs=pairs, repeats=repeats)
    if as_json:
        print_json(result.to_dict())
        return
    print_fields(result.to_dict(), digits=4)


@bench_app.command("plan")
def bench_plan(
    points: Annotated[int, typer.Option("--points", min=100, help="Cloud size.")] = 20000,
    runs: Annotated[int, typer.Option("--runs", min=50, help="Timed runs (at least 50).")] = 50,
    model: Annotated[str, typer.Option("--model", help="Shipped model name.")] = DEFAULT_MODEL,
    noise: Annotated[float, typer.Option("--noise", min=0.0, help="Gaussian noise on the points, metres.")] = 0.001,
    outliers: Annotated[
        float, typer.Option("--outliers", min=0.0, max=1.0, help="Strays within 3 cm, fraction of the points.")
    ] = 0.0,
    cloud_filter: Annotated[str, typer.Option("--cloud-filter", help="robust (default) or none.")] = "robust",
    rerank: Annotated[
        int | None, typer.Option("--rerank", min=0, help="Cells the exact re-rank solves (default: the plan's).")
    ] = None,
    threads: Annotated[
        int, typer.Option("--threads", min=1, help="torch intra-op threads (default: the service's).")
    ] = DEFAULT_TORCH_THREADS,
    as_json: Annotated[bool, typer.Option("--json", help="Print the numbers as JSON.")] = False,
) -> None:
    """Time the in-process planner on a synthetic box of N points (p50, p99, stage medians)."""
    from screwgrasp.benchmarks.plan import run_plan_benchmark
    from screwgrasp.cli.output import reported_errors

    with reported_errors(as_json):
        result = run_plan_benchmark(
            points=points,
            runs=runs,
            model=model,
            noise=noise,
            outliers=outliers,
            cloud_filter=cloud_filter,
            rerank=rerank,
            threads=threads,
        )
    if as_json:
        print_json(result.to_dict())
        return
    typer.echo(
        f"{result.points} points, {result.runs} runs ({result.model}): "
        f"p50 {result.p50_ms:.2f} ms, p99 {result.p99_ms:.2f} ms"
    )
    typer.echo("stages (median ms): " + ", ".join(f"{k} {v:.2f}" for k, v in result.stages_ms.items()))


@bench_app.command("cloud")
def bench_cloud(
    seeds: Annotated[int, typer.Option("--seeds", min=1, help="Seeds per synthetic case.")] = 5,
    real_clouds: Annotated[
        Path | None,
        typer.Option("--real-clouds", help="Folder of the real clouds (default: ../shared/data/real_clouds)."),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the numbers as JSON.")] = False,
) -> None:
    """Robust box against the truth: noise, point count, strays, scene crops, the real clouds."""
    import os

    from screwgrasp.benchmarks.cloud import run_cloud_benchmark

    shared = os.environ.get("SCREWGRASP_SHARED_DATA") or Path(__file__).resolve().parents[3] / "shared" / "data"
    folder = real_clouds or Path(shared) / "real_clouds"
    with progress_bar(10, "cases") as advance:
        result = run_cloud_benchmark(seeds=seeds, real_clouds=folder, progress=advance)
    if as_json:
        print_json(result.to_dict())
        return
    typer.echo("extent error, mm (long, narrow, height): robust mean | robust max |error| | min/max mean")
    for row in result.extents:
        typer.echo(
            f"  {row.case}: {row.robust_mean_mm} | {row.robust_max_abs_mm} | {row.raw_mean_mm}"
            f"  (planned {row.planned}/{row.seeds}, noise {row.noise_mm} mm)"
        )
    for scene in result.scenes:
        typer.echo(
            f"  scene crop, {scene.case}: centre error {scene.centre_error_mm} mm (segment=none: {scene.none_error})"
        )
    for real in result.real:
        typer.echo(f"  {real.cloud}: raw {real.raw_mm}, robust {real.robust_mm}, true {real.true_mm} mm")


@bench_app.command("real-fge")
def bench_real_fge(
    real_clouds: Annotated[
        Path | None, typer.Option("--real-clouds", help="Folder of the real clouds (default ../shared/data).")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the numbers as JSON.")] = False,
) -> None:
    """FGE of the pivot about each bottom edge of the real clouds (k = 5, m = 50, both baselines)."""
    from screwgrasp.benchmarks.real_fge import run_real_fge

    rows = run_real_fge(real_clouds or _shared_data() / "real_clouds")
    if as_json:
        print_json(rows)
        return
    for r in rows:
        base = r["baselines"]
        typer.echo(
            f"{r['cloud']} {r['edge']}: FGE {r['fge']:.3f}, FGE@1 {r['fge_at_1']:.3f} "
            f"(random {base['random']['fge']:.3f} / {base['random']['fge_at_1']:.3f}, "
            f"centre {base['centre']['fge']:.3f} / {base['centre']['fge_at_1']:.3f}), {r['occupied_cells']} cells"
        )


def _shared_data() -> Path:
    """``SCREWGRASP_SHARED_DATA``, else ``shared/data`` beside the checkout."""
    import os

    shared = os.environ.get("SCREWGRASP_SHARED_DATA")
    return Path(shared) if shared else Path(__file__).resolve().parents[3] / "shared" / "data"


@bench_app.command("fge")
def bench_fge(
    trials: Annotated[int, typer.Option("--trials", min=2, help="Synthetic trials per run.")] = 100,
    points: Annotated[int, typer.Option("--points", min=100, help="Points per cloud.")] = 3000,
    workers: Annotated[list[int] | None, typer.Option("--workers", min=1, help="Worker counts (repeatable).")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the numbers as JSON.")] = False,
) -> None:
    """FGE worker throughput (trials/min): serial, then LocalClusters of 1 and 2 workers on the same trials."""
    from screwgrasp.benchmarks.fge import run_fge_benchmark

    result = run_fge_benchmark(trials=trials, points=points, workers=tuple(workers or (1, 2)))
    if as_json:
        print_json(result.to_dict())
        return
    typer.echo(
        f"{result.trials} trials of {result.points} points; serial {result.serial_trials_per_min:.0f} trials/min "
        f"(median {result.serial_median_s * 1e3:.0f} ms a trial)"
    )
    for run in result.runs:
        typer.echo(
            f"{run.workers} worker(s): {run.trials_per_min:.0f} trials/min "
            f"(start-up {run.startup_s:.1f} s, wall {run.wall_s:.1f} s)"
        )
    if result.speedup is not None:
        typer.echo(f"speed-up over 1 worker: {result.speedup:.2f}x")
