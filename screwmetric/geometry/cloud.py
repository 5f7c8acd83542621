"""Point-cloud arrays: validation and the checks every geometric step relies on.

A cloud is an ``(N, 3)`` float array of points in metres, in the frame of the request (the
robot base frame for clouds from the harness and from ``shared/data/real_clouds``).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from screwmetric.compiled import compiled
from screwmetric.errors import DegenerateCloudError, InvalidPointsError, TooFewPointsError

Points = NDArray[np.float64]

#: A cloud whose thinnest principal thickness is below this fraction of its largest one (or
#: below :data:`DEGENERATE_ABSOLUTE` metres) spans no volume: it is planar, collinear or a point.
DEGENERATE_RELATIVE = 1e-5
DEGENERATE_ABSOLUTE = 1e-9


class PointCloud(NamedTuple):
    """Points with optional colours.

    Attributes:
        points: Shape (N, 3), float64, metres.
        colors: Shape (N, 3), float64 in [0, 1], or ``None`` when the source has none.
    """

    points: Points
    colors: NDArray[np.float64] | None = None


def validate_points(points: ArrayLike, *, min_points: int = 1, field: str = "points") -> Points:
    """Check a cloud array's shape, values and size.

    Args:
        points: Shape (N, 3), metres.
        min_points: Smallest accepted N.
        field: Request field name used in error messages.

    Returns:
        The points as a float64 array, shape (N, 3), stored column by column (Fortran order; no
        copy when already so): the planner's per-axis work (``x - c``, ``x[:, 0]``, ``R @ x.T``)
        then runs over N contiguous values instead of N rows of 3 (:func:`take_rows` keeps it).

    Raises:
        InvalidPointsError: not an (N, 3) numeric array, or a NaN/Inf coordinate.
        TooFewPointsError: fewer than ``min_points`` points (an empty cloud included).
    """
    try:
        pts = np.asarray(points, dtype=np.float64, order="F")
    except (TypeError, ValueError) as exc:
        raise InvalidPointsError(f"{field} must be an array of numbers with shape (N, 3)", field=field) from exc
    if pts.ndim != 2 or pts.shape[1] != 3:
        if pts.size == 0:
            raise TooFewPointsError(f"{field} is empty; send at least {min_points} points", field=field)
        raise InvalidPointsError(f"{field} must have shape (N, 3), got {pts.shape}", field=field)
    if pts.shape[0] < min_points:
        raise TooFewPointsError(f"{field} has {pts.shape[0]} points; at least {min_points} are needed", field=field)
    # A finite sum means every value is finite (one pass, no mask); an overflowing sum is checked value by value.
    if not np.isfinite(pts.sum()) and not np.isfinite(pts).all():
        bad = int(np.flatnonzero(~np.isfinite(pts).all(axis=1))[0])
        raise InvalidPointsError(
            f"{field} has NaN or Inf coordinates (first at row {bad}); drop invalid depth pixels before sending",
            field=field,
        )
    return pts


def take_rows(points: Points, rows: NDArray[np.integer[Any]] | NDArray[np.bool_]) -> Points:
    """``points[rows]``, stored column by column like :func:`validate_points`'s output.

    Args:
        points: Shape (N, 3).
        rows: Row indices, or a mask of shape (N,).

    Returns:
        Shape (M, 3), Fortran order (a gather along each of the three contiguous columns;
        ``np.take`` and ``np.compress`` do it several times faster than ``[]`` indexing).
    """
    columns = np.asarray(points, dtype=np.float64).T
    if rows.dtype == np.bool_:
        return np.asarray(np.compress(rows.astype(bool, copy=False), columns, axis=1).T)
    return np.asarray(np.take(columns, rows, axis=1).T)


#: At most this many points (a fixed stride through the cloud) enter the principal axes.
_AXES_SAMPLE = 2048


def principal_thickness(points: Points) -> NDArray[np.float64]:
    """Extent of the cloud along its principal axes, largest first.

    The axes and the extents come from at most 2048 points taken at a fixed stride (a cloud that
    spans a volume does so in any such sample of it; the degeneracy test is a ratio of 1e-5).

    Args:
        points: Shape (N, 3), N >= 1.

    Returns:
        Shape (3,), metres: ``max - min`` of the projections on the covariance eigenvectors.
    """
    return np.asarray(_principal_thickness(points, -(-points.shape[0] // _AXES_SAMPLE)), dtype=np.float64)


@compiled
def _principal_thickness(points: Points, stride: int) -> NDArray[np.float64]:  # pragma: no cover - compiled
    """:func:`principal_thickness` of every ``stride``-th point, in one call (numpy's form is ~50 calls)."""
    sample = points[::stride]
    n = sample.shape[0]
    mean = np.zeros(3)
    for k in range(n):
        for a in range(3):
            mean[a] += sample[k, a]
    mean /= n
    cov = np.zeros((3, 3))
    for k in range(n):
        for a in range(3):
            for b in range(3):
                cov[a, b] += (sample[k, a] - mean[a]) * (sample[k, b] - mean[b])
    _, vecs = np.linalg.eigh(cov)  # ascending eigenvalues
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for k in range(n):
        for axis in range(3):
            v = vecs[:, 2 - axis]  # the largest first
            p = sample[k, 0] * v[0] + sample[k, 1] * v[1] + sample[k, 2] * v[2]
            lo[axis] = min(lo[axis], p)
            hi[axis] = max(hi[axis], p)
    thickness: NDArray[np.float64] = hi - lo
    return thickness


def check_spans_volume(points: Points, *, field: str = "points") -> None:
    """Refuse a cloud that is planar, collinear or a single spot.

    Args:
        points: Shape (N, 3), finite.
        field: Request field name used in error messages.

    Raises:
        TooFewPointsError: fewer than 4 points (no volume can be spanned).
        DegenerateCloudError: the thinnest principal thickness is below
            ``max(DEGENERATE_ABSOLUTE, DEGENERATE_RELATIVE * largest)``.
    """
    if points.shape[0] < 4:
        raise TooFewPointsError(
            f"{field} has {points.shape[0]} points; a bounding box needs at least 4 not on one plane",
            field=field,
        )
    thick = principal_thickness(points)
    limit = max(DEGENERATE_ABSOLUTE, DEGENERATE_RELATIVE * float(thick[0]))
    if thick[0] <= DEGENERATE_ABSOLUTE:
        kind = "all at one spot"
    elif thick[1] <= limit:
        kind = "collinear"
    elif thick[2] <= limit:
        kind = "planar"
    else:
        return
    raise DegenerateCloudError(
        f"{field} is degenerate ({kind}; principal thicknesses {np.round(thick, 9).tolist()} m): "
        "the object must be seen from a view that shows more than one flat side",
        field=field,
    )
