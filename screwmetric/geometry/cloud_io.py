"""Reading and writing point-cloud files: PLY, PCD, XYZ and NPY.

PLY and PCD go through open3d (binary and ASCII, with or without colour); XYZ is whitespace
separated text, one point a line, ``x y z`` optionally followed by ``r g b`` (0..1 or 0..255);
NPY is a float array of shape (N, 3) or (N, 6) (xyz then rgb), loaded without pickle.
Coordinates are metres in whatever frame the file was written in.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from screwmetric.errors import CloudFormatError
from screwmetric.geometry.cloud import PointCloud

#: File suffixes understood by :func:`load_cloud` and :func:`save_cloud`.
SUPPORTED_SUFFIXES = (".ply", ".pcd", ".xyz", ".npy")


def _suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in SUPPORTED_SUFFIXES:
        raise CloudFormatError(
            f"{path.name}: unsupported cloud format {suffix or '(none)'}; use one of {', '.join(SUPPORTED_SUFFIXES)}",
            field="path",
        )
    return suffix


def _split_columns(arr: NDArray[np.float64], path: Path) -> PointCloud:
    if arr.ndim != 2 or arr.shape[1] not in (3, 6):
        raise CloudFormatError(
            f"{path.name}: expected columns x y z [r g b], got an array of shape {arr.shape}",
            field="path",
        )
    points = np.ascontiguousarray(arr[:, :3], dtype=np.float64)
    if arr.shape[1] == 3:
        return PointCloud(points, None)
    colors = np.asarray(arr[:, 3:6], dtype=np.float64)
    if colors.size and colors.max() > 1.0:
        colors = colors / 255.0
    return PointCloud(points, np.clip(colors, 0.0, 1.0))


def load_cloud(path: str | Path) -> PointCloud:
    """Read a point cloud from a PLY, PCD, XYZ or NPY file.

    Args:
        path: File path; the format is chosen by its suffix.

    Returns:
        Points, shape (N, 3) float64 metres, and colours, shape (N, 3) in [0, 1], or ``None``.

    Raises:
        CloudFormatError: missing file, unknown suffix, or a file that does not parse as a cloud.
    """
    p = Path(path)
    suffix = _suffix(p)
    if not p.is_file():
        raise CloudFormatError(f"{p}: no such file", field="path")
    if suffix == ".npy":
        try:
            arr = np.load(p, allow_pickle=False)
        except (ValueError, OSError) as exc:
            raise CloudFormatError(f"{p.name}: not a numeric .npy array ({exc})", field="path") from exc
        return _split_columns(np.asarray(arr, dtype=np.float64), p)
    if suffix == ".xyz":
        try:
            arr = np.loadtxt(p, dtype=np.float64, ndmin=2)
        except ValueError as exc:
            raise CloudFormatError(f"{p.name}: not whitespace-separated numbers ({exc})", field="path") from exc
        return _split_columns(arr, p)
    import open3d as o3d

    try:
        pcd = o3d.io.read_point_cloud(p, format="auto", remove_nan_points=False)
    except RuntimeError as exc:
        raise CloudFormatError(f"{p.name}: open3d could not read it ({exc})", field="path") from exc
    points = np.asarray(pcd.points, dtype=np.float64)
    if points.shape[0] == 0 and p.stat().st_size > 0:
        raise CloudFormatError(f"{p.name}: open3d read no points from it; is it a point cloud?", field="path")
    colors = np.asarray(pcd.colors, dtype=np.float64) if pcd.has_colors() else None
    return PointCloud(points.reshape(-1, 3).copy(), None if colors is None else colors.copy())


def save_cloud(path: str | Path, cloud: PointCloud, *, binary: bool = True) -> Path:
    """Write a point cloud; the format is chosen by the suffix.

    Args:
        path: Destination file.
        cloud: Points (N, 3) and optional colours (N, 3) in [0, 1].
        binary: PLY and PCD only: binary (default) or ASCII encoding.

    Returns:
        The path written.

    Raises:
        CloudFormatError: unknown suffix, or open3d failed to write.
    """
    p = Path(path)
    suffix = _suffix(p)
    points = np.asarray(cloud.points, dtype=np.float64)
    columns = points if cloud.colors is None else np.hstack([points, np.asarray(cloud.colors)])
    if suffix == ".npy":
        np.save(p, columns)
        return p
    if suffix == ".xyz":
        np.savetxt(p, columns, fmt="%.9g")
        return p
    import open3d as o3d

    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    if cloud.colors is not None:
        pcd.colors = o3d.utility.Vector3dVector(np.asarray(cloud.colors, dtype=np.float64))
    if not o3d.io.write_point_cloud(p, pcd, write_ascii=not binary):
        raise CloudFormatError(f"{p}: open3d failed to write the cloud", field="path")
    return p
