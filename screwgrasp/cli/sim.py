"""``screwgrasp sim run`` and ``screwgrasp demo``: the PyBullet harness against the service."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from screwgrasp.cli.output import print_json, reported_errors

sim_app = typer.Typer(help="The PyBullet harness: camera, Panda, tasks, trial files.", no_args_is_help=True)

#: The demo's embedded defaults: a short study, under 5 minutes on 2 cores.
DEMO_CONFIG: dict[str, Any] = {"objects": 4, "screws": 3, "task_trials": 3, "seed": 0}
#: Help of the --sensor option of both commands.
SENSOR_HELP = "Depth sensor model of the captures: d415 (noise, flying pixels, holes, mask errors) or ideal."
#: Help of the --arms option.
ARMS_HELP = (
    "Arms executed on every executed trial, ours among them: ours,centre,top_down,antipodal,antipodal_scored "
    "(default: ours and centre, top_down too on loaded tasks)."
)
#: Help of the --objects-kind option.
OBJECTS_KIND_HELP = (
    "Executed and loaded tasks on objects of these kinds only, every one of the task's size: "
    "box,cylinder,urdf (default: today's eligibility)."
)


def _names(text: str | None) -> tuple[str, ...] | None:
    """A comma-separated option as a tuple of names (None when not given)."""
    return None if text is None else tuple(t.strip() for t in text.split(",") if t.strip())


def _sensor_name(name: str) -> str:
    """The canonical sensor name (raises InvalidInputError, reported as a usage error, for others)."""
    from sim_harness.sensor import sensor_model

    return sensor_model(name).name


def _echo_result(run: Any) -> None:
    from sim_harness.study import to_markdown as study_markdown

    typer.echo("")
    typer.echo(study_markdown(run.summary))
    if run.report is not None:
        typer.echo((Path(run.out) / "fge" / "report.md").read_text())
    if run.service_check is not None:
        c = run.service_check
        typer.echo(f"through POST /v1/evaluations: {c['trial_id']} {c['status']} FGE {c['fge']} ({c['backend']})")
    typer.echo(f"written under {run.out}: trials/, summary.md, summary.json, fge/ (results, report, histogram)")
    typer.echo(f"wall time {run.wall_s:.0f} s")


@sim_app.command("run")
def sim_run(
    objects: Annotated[int, typer.Option("--objects", min=0, help="Objects, random screws (40).")] = 40,
    screws: Annotated[int, typer.Option("--screws", min=0, help="Random screws per object (10).")] = 10,
    tasks: Annotated[
        str,
        typer.Option(
            "--tasks",
            help="random,pivot,pour,screw; loaded: pour_heavy,screw_resist,pivot_wall; "
            "sequences: pivot_pour,pour_return,tumble.",
        ),
    ] = "random,pivot,pour,screw",
    task_trials: Annotated[int, typer.Option("--task-trials", min=0, help="Executed trials per task.")] = 20,
    server: Annotated[str | None, typer.Option("--server", help="Service URL (default: a local one).")] = None,
    transport: Annotated[str, typer.Option("--transport", help="http or grpc for the plan requests.")] = "http",
    grpc_target: Annotated[str | None, typer.Option("--grpc-target", help="host:port of the gRPC server.")] = None,
    token: Annotated[str | None, typer.Option("--token", envvar="SCREWGRASP_API_TOKEN", help="Bearer token.")] = None,
    out: Annotated[Path, typer.Option("--out", help="Output directory.")] = Path("out/study"),
    rerun: Annotated[Path | None, typer.Option("--rerun", help="Write a Rerun recording (.rrd).")] = None,
    seed: Annotated[int, typer.Option("--seed", help="Seed of placements and screws.")] = 0,
    views: Annotated[int, typer.Option("--views", min=1, max=3, help="Camera viewpoints per capture.")] = 3,
    sensor: Annotated[str, typer.Option("--sensor", help=SENSOR_HELP)] = "d415",
    baseline: Annotated[bool, typer.Option("--baseline/--no-baseline", help="Run the centre baseline.")] = True,
    execute_random: Annotated[bool, typer.Option("--execute-random", help="Execute random screws.")] = False,
    rerank: Annotated[
        int | None, typer.Option("--rerank", min=0, help="The plans' exact re-rank (default: the service's).")
    ] = None,
    arms: Annotated[str | None, typer.Option("--arms", help=ARMS_HELP)] = None,
    turn_segments: Annotated[
        int,
        typer.Option(
            "--turn-segments",
            min=0,
            help="Send our grasp's plan the task's turn as N equal screws, scored along it (0: the bare screw).",
        ),
    ] = 1,
    objects_kind: Annotated[str | None, typer.Option("--objects-kind", help=OBJECTS_KIND_HELP)] = None,
    evaluate: Annotated[bool, typer.Option("--evaluate/--no-evaluate", help="FGE worker and report.")] = True,
    scheduler: Annotated[str | None, typer.Option("--scheduler", help="Dask scheduler for the FGE run.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the summaries as JSON.")] = False,
) -> None:
    """Run the simulated study: capture, plan through the client, execute, write trial files, evaluate."""
    from screwgrasp.study_runner import run_study
    from sim_harness.study import StudyConfig

    with reported_errors(as_json):
        config = StudyConfig(
            objects=objects,
            screws=screws,
            tasks=tuple(t.strip() for t in tasks.split(",") if t.strip()),
            task_trials=task_trials,
            seed=seed,
            views=views,
            baseline=baseline,
            sensor=_sensor_name(sensor),
            execute_random=execute_random,
            rerank=rerank,
            arms=_names(arms),
            object_kinds=_names(objects_kind),
            turn_segments=turn_segments,
        )
        run = run_study(
            config,
            out,
            server=server,
            transport=transport,
            grpc_target=grpc_target,
            token=token,
            evaluate=evaluate,
            scheduler=scheduler,
            rerun=rerun,
            progress=None if as_json else (lambda line: typer.echo(line, err=True)),
        )
    if as_json:
        print_json(
            {
                "summary": run.summary.to_dict(),
                "fge": run.fge,
                "report": run.report,
                "wall_s": run.wall_s,
                "out": run.out,
            }
        )
        return
    _echo_result(run)


def demo(
    out: Annotated[Path, typer.Option("--out", help="Output directory.")] = Path("out/demo"),
    sensor: Annotated[str, typer.Option("--sensor", help=SENSOR_HELP)] = "d415",
    as_json: Annotated[bool, typer.Option("--json", help="Print the summaries as JSON.")] = False,
) -> None:
    """The simulated end-to-end demo: service on loopback, a short study, the FGE worker, the report."""
    import shutil

    from screwgrasp.study_runner import run_study
    from sim_harness.study import StudyConfig

    with reported_errors(as_json):
        config = StudyConfig(**DEMO_CONFIG, sensor=_sensor_name(sensor))
        if out.exists():
            shutil.rmtree(out)  # the demo always starts afresh
        run = run_study(
            config,
            out,
            evaluate=True,
            check_service=True,
            workers=2,
            rerun=out / "demo.rrd",
            progress=None if as_json else (lambda line: typer.echo(line, err=True)),
        )
    if as_json:
        print_json(
            {"summary": run.summary.to_dict(), "fge": run.fge, "report": run.report, "service_check": run.service_check}
        )
        return
    _echo_result(run)
