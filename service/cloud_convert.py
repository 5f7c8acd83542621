"""Packed clouds: little-endian float32 x, y, z bytes, and their base64 form in trial files and score requests."""

from __future__ import annotations

import base64
import binascii
from typing import Any

import numpy as np
from numpy.typing import NDArray

from screwmetric.errors import InvalidPointsError
from service.schemas import CloudIn


def points_from_bytes(data: bytes) -> NDArray[np.float64]:
    """Packed little-endian float32 x, y, z triples as an (N, 3) float64 array (no per-point objects)."""
    if len(data) % 12:
        raise InvalidPointsError(
            f"points are float32 x, y, z triples (12 bytes a point); {len(data)} bytes is not a multiple of 12",
            field="points",
        )
    return np.frombuffer(data, dtype="<f4").reshape(-1, 3).astype(np.float64)


def cloud_to_wire(points: NDArray[np.floating[Any]]) -> CloudIn:
    """A cloud as the packed base64 float32 form of trial files.

    Args:
        points: Shape (N, 3), metres.
    """
    arr = np.ascontiguousarray(np.asarray(points, dtype="<f4").reshape(-1, 3))
    return CloudIn(count=int(arr.shape[0]), data=base64.b64encode(arr.tobytes()).decode("ascii"))


def cloud_to_domain(cloud: CloudIn) -> NDArray[np.float64]:
    """Decode a trial's cloud to an (N, 3) float64 array.

    Raises:
        InvalidPointsError: bad base64 or a length that disagrees with ``count``.
    """
    try:
        raw = base64.b64decode(cloud.data, validate=True)
    except (binascii.Error, ValueError) as exc:
        raise InvalidPointsError("cloud.data is not valid base64", field="cloud.data") from exc
    points = points_from_bytes(raw)
    if points.shape[0] != cloud.count:
        raise InvalidPointsError(
            f"cloud.count is {cloud.count} but cloud.data holds {points.shape[0]} points", field="cloud.count"
        )
    return points
