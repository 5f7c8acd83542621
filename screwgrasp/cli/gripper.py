"""``screwgrasp gripper``: the shipped gripper descriptions, and GraspGen's gripper YAML as one of ours."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from screwgrasp.cli.output import print_json, reported_errors

gripper_app = typer.Typer(
    help="Parallel-jaw grippers: the shipped descriptions, GraspGen's YAML.", no_args_is_help=True
)


@gripper_app.command("list")
def gripper_list(as_json: Annotated[bool, typer.Option("--json", help="Print them as JSON.")] = False) -> None:
    """The shipped descriptions (a plan's ``gripper`` names one; lengths in metres, TCP frame)."""
    from service.planner.gripper_catalogue import GRIPPERS, LENGTHS

    rows = {name: {k: getattr(g, k) for k in LENGTHS} for name, g in GRIPPERS.items()}
    if as_json:
        print_json(rows)
        return
    typer.echo(f"{'name':<20} " + " ".join(f"{k:>16}" for k in LENGTHS))
    for name, lengths in rows.items():
        typer.echo(f"{name:<20} " + " ".join(f"{v:>16.4f}" for v in lengths.values()))


@gripper_app.command("from-graspgen")
def gripper_from_graspgen_yaml(
    path: Annotated[Path, typer.Argument(help="A GraspGen gripper YAML (config/grippers/NAME.yaml).")],
    base: Annotated[str, typer.Option("--base", help="Shipped description for the lengths GraspGen keeps in URDF.")],
    name: Annotated[str | None, typer.Option("--name", help="The gripper's name (default: the file's stem).")] = None,
) -> None:
    """Print the gripper as a plan's ``gripper`` JSON: GraspGen's width and depth over ``--base``'s lengths."""
    import yaml

    from screwmetric.errors import InvalidInputError
    from service.planner.gripper_catalogue import gripper_from_graspgen

    with reported_errors(True):
        try:
            config = yaml.safe_load(path.read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise InvalidInputError(f"{path}: {exc}", field="path") from exc
        if not isinstance(config, dict):
            raise InvalidInputError(f"{path}: a YAML mapping expected", field="path")
        gripper = gripper_from_graspgen(config, name=name or path.stem, base=base)
    print_json(gripper)
