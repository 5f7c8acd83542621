"""``screwgrasp cloud``: read a point-cloud file and report its bounding box."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from screwgrasp.cli.output import print_json, reported_errors

cloud_app = typer.Typer(help="Point-cloud files: read, box, convert.", no_args_is_help=True)


@cloud_app.command("info")
def cloud_info(
    path: Annotated[Path, typer.Argument(help="Cloud file: .ply, .pcd, .xyz or .npy (metres).")],
    bbox: Annotated[str, typer.Option("--bbox", help="Box method: gravity, minimal or pca.")] = "gravity",
    up: Annotated[tuple[float, float, float], typer.Option("--up", help="Up direction in the cloud's frame.")] = (
        0.0,
        0.0,
        1.0,
    ),
    as_json: Annotated[bool, typer.Option("--json", help="Print the result as JSON.")] = False,
) -> None:
    """Print the number of points and the bounding box (centre, rotation, extents, vertices)."""
    from screwmetric.geometry import bounding_box, load_cloud

    with reported_errors(as_json):
        cloud = load_cloud(path)
        box = bounding_box(cloud.points, bbox, up)  # type: ignore[arg-type]
    payload = {
        "path": str(path),
        "points": int(cloud.points.shape[0]),
        "has_colors": cloud.colors is not None,
        "bbox_method": bbox,
        "bounding_box": {
            "center": box.center.tolist(),
            "rotation": box.rotation.tolist(),
            "extents": box.extents.tolist(),
            "vertices": box.vertices().tolist(),
        },
    }
    if as_json:
        print_json(payload)
        return
    typer.echo(f"{path}: {payload['points']} points{' with colour' if cloud.colors is not None else ''}")
    typer.echo(f"box ({bbox}): centre {box.center.round(4).tolist()} m, extents {box.extents.round(4).tolist()} m")
    typer.echo(f"axes (columns): {box.rotation.round(4).tolist()}")


@cloud_app.command("convert")
def cloud_convert(
    source: Annotated[Path, typer.Argument(help="Input cloud file.")],
    destination: Annotated[Path, typer.Argument(help="Output file; the suffix picks the format.")],
    as_json: Annotated[bool, typer.Option("--json", help="Print the result as JSON.")] = False,
) -> None:
    """Convert a cloud between PLY, PCD, XYZ and NPY."""
    from screwmetric.geometry import load_cloud, save_cloud

    with reported_errors(as_json):
        cloud = load_cloud(source)
        save_cloud(destination, cloud)
    if as_json:
        print_json({"source": str(source), "destination": str(destination), "points": int(cloud.points.shape[0])})
    else:
        typer.echo(f"wrote {cloud.points.shape[0]} points to {destination}")
