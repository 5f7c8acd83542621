"""``screwgrasp metric``: the SOCP grasp metric of one grasp read from a JSON file."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from screwgrasp.cli.output import print_json, reported_errors
from screwmetric.errors import InvalidInputError


def metric(
    request: Annotated[
        Path,
        typer.Option(
            "--request",
            "-r",
            help="JSON file with c1, n1, c2, n2, l in {O} (inward normals), optional env "
            "[{point, normal}] and any of mu, mu_env, e_r, f_max, mass, gravity, com, solver.",
        ),
    ],
    as_json: Annotated[bool, typer.Option("--json", help="Print the result as JSON.")] = False,
) -> None:
    """Solve the task-dependent grasp metric (DESIGN.md section 4) for one contact pair."""
    from screwmetric.socp import solve_fast, solve_reference
    from service.convert import metric_request_to_domain, metric_result_to_wire
    from service.schemas import MetricRequest

    with reported_errors(as_json):
        try:
            text = request.read_bytes()
        except OSError as exc:
            raise InvalidInputError(f"cannot read {request}: {exc.strerror}", field="request") from exc
        body = MetricRequest.model_validate_json(text)
        instance, params = metric_request_to_domain(body)
        solve = solve_reference if body.solver == "reference" else solve_fast
        result = metric_result_to_wire(solve(instance, params))
    if as_json:
        print_json(result.model_dump(mode="json"))
        return
    typer.echo(f"status: {result.status}")
    typer.echo(f"eta:    {'-' if result.eta is None else f'{result.eta:.6f} N m'}")
    if result.forces is not None:
        for i, finger in enumerate(result.forces.fingers, start=1):
            f = ", ".join(f"{v:+.3f}" for v in finger.force)
            typer.echo(f"finger {i}: F = ({f}) N, f_n = {finger.normal_force:.3f} N, tau = {finger.torsion:+.4f} N m")
        for k, env in enumerate(result.forces.env, start=1):
            f = ", ".join(f"{v:+.3f}" for v in env.force)
            typer.echo(f"env {k}:    G = ({f}) N")
