"""The ``screwgrasp`` command line (typer). Each command module imports its heavy dependencies lazily."""

from __future__ import annotations

import typer

from screwgrasp.cli.bench import bench_app
from screwgrasp.cli.cloud import cloud_app
from screwgrasp.cli.datagen import datagen
from screwgrasp.cli.fge import fge_app
from screwgrasp.cli.gripper import gripper_app
from screwgrasp.cli.metric import metric
from screwgrasp.cli.model import model_app, train
from screwgrasp.cli.numbers import numbers_app
from screwgrasp.cli.plan import plan
from screwgrasp.cli.score import score
from screwgrasp.cli.serve import serve
from screwgrasp.cli.sim import demo, sim_app

app = typer.Typer(
    name="screwgrasp",
    help="Task-oriented grasp planning: SOCP metric, planner, service, FGE worker, simulated study.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)
app.command("serve")(serve)
app.command("plan")(plan)
app.command("metric")(metric)
app.command("score")(score)
app.add_typer(fge_app, name="fge")
app.command("demo")(demo)
app.add_typer(sim_app, name="sim")
app.command("datagen")(datagen)
app.command("train")(train)
app.add_typer(model_app, name="model")
app.add_typer(bench_app, name="bench")
app.add_typer(cloud_app, name="cloud")
app.add_typer(gripper_app, name="gripper")
app.add_typer(numbers_app, name="numbers")


def main() -> None:
    """Entry point of the ``screwgrasp`` console script."""
    app()
