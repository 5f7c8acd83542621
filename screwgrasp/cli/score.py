"""``screwgrasp score``: candidate grasps of any generator re-ranked for the task, on a cloud file."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from screwgrasp.cli.output import print_json, reported_errors
from screwgrasp.cli.plan import (
    CloudArg,
    CloudFilterOpt,
    EnvOpt,
    HintOpt,
    ScrewAxisOpt,
    ScrewPointOpt,
    ScrewsOpt,
    SegmentOpt,
    UpOpt,
    _cloud,
    _params,
    _task_flags,
)

GRASPS_HELP = (
    "Candidates: a .npy (K, 4, 4) array of poses, or JSON: a list of 4x4 matrices or of grasp objects "
    '({"matrix"} or {"position", "quaternion_xyzw"}, with "width" and anygrasp\'s "depth"), or {"grasps": [...]}.'
)


def _grasps(path: Path) -> list[dict[str, Any]]:
    """The candidates of a ``--grasps`` file as the request's grasp objects."""
    import json

    import numpy as np

    from screwmetric.errors import InvalidInputError

    try:
        if path.suffix == ".npy":
            value: Any = np.load(path, allow_pickle=False).tolist()
        else:
            value = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise InvalidInputError(f"--grasps {path}: {exc}", field="grasps") from exc
    if isinstance(value, dict):
        value = value.get("grasps")
    if not isinstance(value, list):
        raise InvalidInputError(f"--grasps {path}: a list of grasps expected", field="grasps")
    return [g if isinstance(g, dict) else {"matrix": g} for g in value]


def score(
    cloud: CloudArg,
    grasps: Annotated[Path, typer.Option("--grasps", help=GRASPS_HELP)],
    convention: Annotated[
        str, typer.Option("--convention", help="screwgrasp, graspgen, anygrasp, contact_graspnet or gpd.")
    ] = "screwgrasp",
    screw_axis: ScrewAxisOpt = None,
    screw_point: ScrewPointOpt = None,
    screws: ScrewsOpt = None,
    up: UpOpt = (0.0, 0.0, 1.0),
    env_contact: EnvOpt = None,
    cloud_filter: CloudFilterOpt = "robust",
    segment: SegmentOpt = "none",
    object_hint: HintOpt = None,
    gripper: Annotated[
        str | None, typer.Option("--gripper", help='The hand, as JSON: \'{"name": "robotiq_2f_85"}\'.')
    ] = None,
    load: Annotated[str | None, typer.Option("--load", help="Mass, centre of mass and task load, as JSON.")] = None,
    contact: Annotated[str | None, typer.Option("--contact", help="The metric's contact model, as JSON.")] = None,
    frame_id: Annotated[str | None, typer.Option("--frame-id", help="Name of the cloud's frame.")] = None,
    topic: Annotated[str | None, typer.Option("--topic", help="The bag's PointCloud2 topic.")] = None,
    message: Annotated[int, typer.Option("--message", min=0, help="Which message of --topic.")] = 0,
    as_json: Annotated[bool, typer.Option("--json", help="Print exactly the HTTP response body.")] = False,
) -> None:
    """Re-rank candidate grasps (any generator's, in a named convention) by the task's SOCP on the cloud."""
    from service.planner.rescore import score_grasps
    from service.ros import with_cloud_header
    from service.schemas import TaskParams
    from service.score_convert import score_params_to_domain, score_result_to_body
    from service.score_schemas import ScoreParams, ScoreResponse

    with reported_errors(as_json):
        flags: dict[str, Any] = {
            **_task_flags(gripper, load, contact, screws),
            **({} if frame_id is None else {"frame_id": frame_id}),
        }
        points, message_cloud = _cloud(cloud, topic, message)
        shared = _params(screw_axis, screw_point, up, env_contact, object_hint, cloud_filter, segment, **flags)
        if message_cloud is not None:  # a bag's message: its header's frame, as over HTTP
            shared = with_cloud_header(shared, message_cloud)
        task_fields = shared.model_dump(include=set(TaskParams.model_fields), exclude_unset=True)
        params = ScoreParams.model_validate({**task_fields, "convention": convention, "grasps": _grasps(grasps)})
        task, T_request_tcp, openings, options = score_params_to_domain(params)
        result = score_grasps(points, task, T_request_tcp, options, openings=openings)
        body = score_result_to_body(result, params.frame_id, params.convention, params.bbox_method)
        ScoreResponse.model_validate(body)  # the CLI's --json is the HTTP body, validated
    if as_json:
        print_json(body)
        return
    typer.echo(f"{cloud}: {points.shape[0]} points, frame {params.frame_id}; {len(body['candidates'])} candidates")
    typer.echo(f"{'rank':>4} {'index':>5} {'eta (N m)':>10} {'score':>6} {'width':>6}  {'position (m)':<28} reason")
    for c in body["candidates"]:
        eta = "-" if c["eta"] is None else f"{c['eta']:.4f}"
        sc = "-" if c["score"] is None else f"{c['score']:.3f}"
        pos = " ".join(f"{v:+.4f}" for v in c["pose"]["position"])
        why = c["reason"] or (c["status"] if c["eta"] is None else "")
        typer.echo(f"{c['rank']:>4} {c['index']:>5} {eta:>10} {sc:>6} {c['width']:6.4f}  {pos:<28} {why}")
    typer.echo("timing (ms): " + ", ".join(f"{k} {v:.2f}" for k, v in body["timing_ms"].items()))
