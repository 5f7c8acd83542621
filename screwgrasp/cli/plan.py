"""``screwgrasp plan``: the planner on a cloud file."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from screwgrasp_client import PoseChecks

from models.names import DEFAULT_MODEL
from screwgrasp.cli.output import print_json, reported_errors

if TYPE_CHECKING:
    from service.ros import RosCloud
    from service.schemas import PlanParams

Vec3Opt = tuple[float, float, float]
CloudArg = Annotated[
    Path,
    typer.Argument(
        help="Cloud file (.ply, .pcd, .xyz, .npy), metres, request frame; or a bag (rosbag2 directory, .mcap, "
        ".db3, ROS 1 .bag) with --topic: a sensor_msgs/PointCloud2 in its own frame."
    ),
]
AxisOpt = Annotated[Vec3Opt, typer.Option("--screw-axis", help="Unit direction of the task screw.")]
PointOpt = Annotated[Vec3Opt, typer.Option("--screw-point", help="A point on the task screw, metres.")]
ScrewAxisOpt = Annotated[
    Vec3Opt | None, typer.Option("--screw-axis", help="Unit direction of the task screw (or give --screws).")
]
ScrewPointOpt = Annotated[
    Vec3Opt | None, typer.Option("--screw-point", help="A point on the task screw, metres (or give --screws).")
]
ScrewsOpt = Annotated[
    Path | None,
    typer.Option(
        "--screws",
        help='A task as a sequence of screws: a JSON file [{"axis", "point", "angle", "env_contacts"?}, ...] '
        "(request frame at the start, radians).",
    ),
]
UpOpt = Annotated[Vec3Opt, typer.Option("--up", help="Up direction in the cloud's frame.")]
CloudFilterOpt = Annotated[
    str,
    typer.Option("--cloud-filter", help="robust (drop outliers, fit the box faces to the sensor noise) or none."),
]
SegmentOpt = Annotated[
    str,
    typer.Option(
        "--segment", help="none (the cloud is one object) or auto (a scene crop: drop the support, keep one cluster)."
    ),
]
HintOpt = Annotated[
    Vec3Opt | None,
    typer.Option("--object-hint", help="A point near the wanted object, metres (with --segment auto)."),
]
EnvOpt = Annotated[
    list[str] | None,
    typer.Option("--env-contact", help='Environment contact "PX PY PZ NX NY NZ" (point, inward normal); repeatable.'),
]


def _json_object(text: str, flag: str, field: str) -> dict[str, Any]:
    """A flag's JSON object (``--gripper``, ``--load``, ``--contact``)."""
    import json

    from screwmetric.errors import InvalidInputError

    try:
        value = json.loads(text)
    except ValueError as exc:
        raise InvalidInputError(f"{flag} {text!r}: a JSON object expected", field=field) from exc
    if not isinstance(value, dict):
        raise InvalidInputError(f"{flag} {text!r}: a JSON object expected", field=field)
    return value


def _screws(path: Path) -> list[Any]:
    """The segments of a ``--screws`` file: a JSON list of ``{axis, point, angle, env_contacts?}`` objects."""
    import json

    from screwmetric.errors import InvalidInputError

    try:
        value = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise InvalidInputError(f"--screws {path}: {exc}", field="screws") from exc
    if not isinstance(value, list):
        raise InvalidInputError(f"--screws {path}: a JSON list of segments expected", field="screws")
    return value


def _task_flags(gripper: str | None, load: str | None, contact: str | None, screws: Path | None) -> dict[str, Any]:
    """The request fields of ``--gripper``, ``--load``, ``--contact`` (JSON) and ``--screws`` (a file), those given."""
    flags: dict[str, Any] = {}
    for key, text in (("gripper", gripper), ("load", load), ("contact", contact)):
        if text is not None:
            flags[key] = _json_object(text, f"--{key}", key)
    if screws is not None:
        flags["screws"] = _screws(screws)
    return flags


def _params(
    axis: Vec3Opt | None,
    point: Vec3Opt | None,
    up: Vec3Opt,
    env: list[str] | None,
    object_hint: Vec3Opt | None,
    cloud_filter: str,
    segment: str,
    **extra: Any,
) -> PlanParams:
    """The plan parameters of a command's flags: the task, the cloud options, and ``extra`` as they are.

    The screw is ``axis`` and ``point`` when either is given; ``extra`` may carry ``screws`` instead.
    """
    from screwmetric.errors import InvalidInputError
    from service.schemas import EnvContactIn, PlanParams, ScrewIn

    contacts = []
    for text in env or []:
        try:
            values = [float(v) for v in text.replace(",", " ").split()]
        except ValueError as exc:
            raise InvalidInputError(f"--env-contact {text!r}: six numbers expected", field="env_contacts") from exc
        if len(values) != 6:
            raise InvalidInputError(f"--env-contact {text!r}: six numbers expected", field="env_contacts")
        contacts.append(EnvContactIn(point=values[:3], normal=values[3:]))
    given = axis is not None or point is not None
    return PlanParams(
        screw=ScrewIn(axis=None if axis is None else list(axis), point=None if point is None else list(point))
        if given
        else None,
        up=list(up),
        env_contacts=contacts,
        object_hint=None if object_hint is None else list(object_hint),
        cloud_filter=cloud_filter,
        segment=segment,
        **extra,
    )


def _cloud(path: Path, topic: str | None, message: int) -> tuple[Any, RosCloud | None]:
    """The points of a cloud file, or of a bag's ``message``-th PointCloud2 on ``topic`` (with the message)."""
    from screwmetric.errors import InvalidInputError
    from screwmetric.geometry import load_cloud
    from service.ros import is_bag, read_bag_cloud

    if not is_bag(path):
        if topic is not None:
            raise InvalidInputError(f"--topic is for bags; {path.name} is a cloud file", field="topic")
        return load_cloud(path).points, None
    if topic is None:
        raise InvalidInputError(f"{path.name} is a bag: name its PointCloud2 topic with --topic", field="topic")
    cloud = read_bag_cloud(path, topic, message)
    return cloud.points, cloud


def plan(
    cloud: CloudArg,
    screw_axis: ScrewAxisOpt = None,
    screw_point: ScrewPointOpt = None,
    screws: ScrewsOpt = None,
    up: UpOpt = (0.0, 0.0, 1.0),
    env_contact: EnvOpt = None,
    cloud_filter: CloudFilterOpt = "robust",
    segment: SegmentOpt = "none",
    object_hint: HintOpt = None,
    scorer: Annotated[str, typer.Option("--scorer", help="network (fast) or socp (exact, slow).")] = "network",
    bbox: Annotated[str, typer.Option("--bbox", help="gravity, minimal or pca.")] = "gravity",
    grid_pitch: Annotated[float, typer.Option("--grid-pitch", help="Grid spacing, metres.")] = 0.01,
    threshold: Annotated[float, typer.Option("--threshold", help="Region threshold (relative).")] = 0.7,
    max_poses: Annotated[int, typer.Option("--max-poses", help="Most poses returned.")] = 10,
    heuristic: Annotated[str, typer.Option("--heuristic", help="cells or random.")] = "cells",
    certify: Annotated[bool, typer.Option("--certify", help="Solve the SOCP for every pose.")] = False,
    rerank: Annotated[
        int | None,
        typer.Option("--rerank", min=0, help="Cells the exact SOCP re-ranks (default: the service's; 0: none)."),
    ] = None,
    include: Annotated[
        list[str] | None,
        typer.Option(
            "--include",
            help="Heavy parts of the answer to add (repeatable): grid, region_points, point_scores, or all.",
        ),
    ] = None,
    frame_id: Annotated[
        str | None, typer.Option("--frame-id", help="Name of the cloud's frame (default: the bag's, else base).")
    ] = None,
    topic: Annotated[str | None, typer.Option("--topic", help="The bag's PointCloud2 topic.")] = None,
    message: Annotated[int, typer.Option("--message", min=0, help="Which message of --topic (0: the first).")] = 0,
    stamp_ns: Annotated[
        int | None, typer.Option("--stamp-ns", min=0, help="The cloud's time, ns (default: the bag's, else 0).")
    ] = None,
    answer_format: Annotated[
        str,
        typer.Option(
            "--format", help="screwgrasp, or ros: add the poses as geometry_msgs/PoseStamped and moveit_msgs/Grasp."
        ),
    ] = "screwgrasp",
    gripper: Annotated[
        str | None,
        typer.Option("--gripper", help="Gripper fields over the Panda hand's, as JSON: '{\"max_opening\": 0.085}'."),
    ] = None,
    load: Annotated[
        str | None,
        typer.Option(
            "--load",
            help='Mass, centre of mass and task load, as JSON: \'{"mass": 1.2, "torque": [0, 0, -0.3]}\' '
            "(request frame; fields mass, com, force, point, torque).",
        ),
    ] = None,
    contact: Annotated[
        str | None,
        typer.Option(
            "--contact",
            help='The metric\'s contact model, as JSON: \'{"mu": 0.5, "f_max": 40}\' (fields mu, mu_env, e_r, f_max).',
        ),
    ] = None,
    model: Annotated[str, typer.Option("--model", help="Shipped network for the network scorer.")] = DEFAULT_MODEL,
    as_json: Annotated[bool, typer.Option("--json", help="Print exactly the HTTP response body.")] = False,
    rerun: Annotated[Path | None, typer.Option("--rerun", help="Write a Rerun recording (.rrd).")] = None,
) -> None:
    """Plan the ideal grasping region and ranked Panda poses for a task screw (or a sequence: --screws)."""
    from screwmetric.geometry.screw import Screw
    from service.convert import plan_params_to_domain, plan_result_to_wire
    from service.planner.pipeline import network_scorer, plan_task
    from service.ros import ros_answer, with_cloud_header
    from service.schemas import INCLUDE_PARTS

    with reported_errors(as_json):
        flags: dict[str, Any] = {
            "scorer": scorer,
            "bbox_method": bbox,
            "grid_pitch": grid_pitch,
            "threshold": threshold,
            "max_poses": max_poses,
            "heuristic": heuristic,
            "certify": certify,
            **({} if rerank is None else {"rerank": rerank}),
            "include": list(INCLUDE_PARTS) if include and "all" in include else list(include or []),
            "format": answer_format,
            **_task_flags(gripper, load, contact, screws),
        }
        points, message_cloud = _cloud(cloud, topic, message)
        flags |= {k: v for k, v in (("frame_id", frame_id), ("stamp_ns", stamp_ns)) if v is not None}
        params = _params(screw_axis, screw_point, up, env_contact, object_hint, cloud_filter, segment, **flags)
        if message_cloud is not None:  # a bag's message: its header's frame and stamp, as over HTTP
            params = with_cloud_header(params, message_cloud)
        task, options = plan_params_to_domain(params)
        pair_scorer = network_scorer(model) if options.scorer == "network" else None
        result = plan_task(points, task, options, scorer=pair_scorer)
        body = plan_result_to_wire(result, params.frame_id, bbox, params.include)  # validated: not on a hot path
        if params.format == "ros":
            body.ros = ros_answer(body.model_dump(mode="json"), params.stamp_ns)
        if rerun is not None:
            from service.planner.rerun_log import write_plan_recording

            first = task if isinstance(task, Screw) else task[0].screw  # the recording draws one screw
            write_plan_recording(rerun, points, first, options, result)
    if as_json:
        print_json(body.model_dump(mode="json"))
        return
    b = body.bounding_box
    typer.echo(f"{cloud}: {points.shape[0]} points, frame {params.frame_id}")
    typer.echo(
        f"box ({b.method}): centre {[round(v, 4) for v in b.center]} m, extents {[round(v, 4) for v in b.extents]} m"
    )
    for f in body.contact_faces:
        typer.echo(
            f"faces {f.index}: normal {[round(v, 3) for v in f.normal]}, width {f.width:.4f} m, grid {f.grid_shape}"
        )
    region = body.region
    typer.echo(
        f"region: {region.count} points, scores {region.score_min:.3f}-{region.score_max:.3f}, centroid "
        f"{[round(v, 4) for v in region.centroid]} m; scorer {body.scorer} ({body.model})"
    )
    typer.echo(f"{'rank':>4} {'score':>6} {'face':>4}  {'position (m)':<28} {'quaternion xyzw':<34} {'width':>6}")
    for p in body.poses:
        pos = " ".join(f"{v:+.4f}" for v in p.position)
        quat = " ".join(f"{v:+.4f}" for v in p.quaternion_xyzw)
        eta = ""
        if p.certificate is not None:
            eta = f"  eta {p.certificate.eta:.4f} N m" if p.certificate.eta is not None else f"  {p.certificate.status}"
        typer.echo(f"{p.rank:>4} {p.score:6.3f} {p.approach_face:>4}  {pos:<28} {quat:<34} {p.width:6.4f}{eta}")
    typer.echo(PoseChecks.from_json(body.pose_checks.model_dump()).summary())
    if body.sequence is not None:
        seq = body.sequence
        typer.echo(f"sequence: {len(seq.segments)} segments, {len(seq.grasps)} grasps ({seq.regrasps} regrasps)")
        for g in seq.grasps:
            best = f"best pose at {[round(v, 4) for v in g.poses[0].position]} m" if g.poses else "no pose"
            typer.echo(f"  grasp for segments {g.first}-{g.last}: {g.region_cells} cells, {len(g.poses)} poses, {best}")
    typer.echo("timing (ms): " + ", ".join(f"{k} {v:.2f}" for k, v in body.timing_ms.items()))
    if rerun is not None:
        typer.echo(f"rerun recording: {rerun}")
