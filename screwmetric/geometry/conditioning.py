"""Cloud conditioning: what a depth camera sends, made fit for a box (DESIGN.md section 2, step 1b).

A depth camera's cloud of one object carries Gaussian depth noise (about 1 mm at 0.4 m for a
RealSense D415), flying pixels at depth edges, registration error between views, and mask bleed
onto the table. Two plan options decide what is done about it before the box is fitted:

* ``segment="auto"`` (a scene crop, :mod:`screwmetric.geometry.segmentation`): the support plane
  is found by RANSAC (open3d's ``segment_plane``; a plane counts as support when its normal is
  within 10 degrees of ``up`` and the rest of the cloud stands on it) and removed with every point
  below it; the rest is clustered (open3d's DBSCAN, on a voxel-thinned copy for speed,
  labels carried back to every point); clusters of fewer than ``min_points`` points are dropped;
  the cluster nearest ``object_hint`` (its nearest point) is kept, else the largest.
* ``cloud_filter="robust"`` (:mod:`screwmetric.geometry.outliers`): statistical outliers are
  removed by a voxel-density test (a point is kept when its 3 x 3 x 3 voxel neighbourhood holds at
  least 20 % of the median neighbourhood count), then the small detached pieces (clumps of flying
  pixels that landed on the table behind the object: dense, but apart from it), then the points
  at the support's level outside the footprint of the object above them (the same flying pixels,
  where they touch the object's mask bleed on the table), and
  :mod:`screwmetric.geometry.edges` fits each box face with a model of the sensor noise instead
  of taking min/max.

Why not open3d's ``remove_statistical_outlier``: on 20,000 points it takes 26-46 ms on this
project's 2-core machine (k = 10-20 neighbours), several times the planner's whole budget; the
voxel-density test and the pieces take about 2.5 ms together (docs/geometry.md). Support planes
and clusters use open3d, whose RANSAC and DBSCAN are the well-kept implementations; they run only
for ``segment="auto"``.

Every removal is counted in :class:`CloudReport`: ``received = kept + outliers + support + other``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from screwmetric.errors import InvalidInputError, NoObjectFoundError
from screwmetric.geometry.cloud import take_rows
from screwmetric.geometry.outliers import density_outliers, detached_pieces, neighbourhood_density, off_footprint
from screwmetric.geometry.segmentation import SUPPORT_BAND, SupportPlane, cluster_labels, find_support_plane

Array = NDArray[np.float64]
CloudFilter = Literal["robust", "none"]
Segment = Literal["none", "auto"]


@dataclass(frozen=True)
class CloudReport:
    """What conditioning did to one received cloud (point counts).

    Every received point is counted once: ``received = kept + outliers + support + other`` is a
    property, so the counts cannot disagree.

    Attributes:
        kept: Points the box, the region and the poses are built on.
        outliers: Removed by the statistical filter.
        support: Removed as the support plane (``segment="auto"``).
        other: Points of clusters other than the object's, or of clusters too small to be one.
        clusters: Clusters of at least ``min_points`` points found (1 when ``segment="none"``).
        cloud_filter: ``robust`` or ``none``.
        segment: ``none`` or ``auto``.
        estimator: How the box extents were estimated: ``edge_fit`` or ``min_max``.
        noise: The depth noise the edge fit estimated (median over the fitted faces), metres, or
            ``None`` with ``min_max``.
        support_plane: The plane removed, if any.
    """

    kept: int
    outliers: int
    support: int
    other: int
    clusters: int
    cloud_filter: str
    segment: str
    estimator: str
    noise: float | None = None
    support_plane: SupportPlane | None = None

    @property
    def received(self) -> int:
        """Points in the request: ``kept + outliers + support + other``."""
        return self.kept + self.outliers + self.support + self.other


@dataclass(frozen=True)
class Conditioned:
    """A conditioned cloud.

    Attributes:
        points: The kept points, shape (M, 3), request frame.
        indices: Their rows in the received cloud, shape (M,).
        scene: Points that are not the object but are still there for the hand to hit (other
            clusters; the support is checked as a plane), shape (K, 3).
        report: The counts (``estimator`` and ``noise`` are filled in by the box fit).
        spacing: Typical distance between neighbouring points, metres (``robust`` only).
    """

    points: Array
    indices: NDArray[np.int64]
    scene: Array
    report: CloudReport
    spacing: float | None = None


def condition_cloud(
    points: Array,
    up: Array,
    *,
    cloud_filter: CloudFilter = "robust",
    segment: Segment = "none",
    object_hint: ArrayLike | None = None,
    min_points: int = 50,
) -> Conditioned:
    """Segment (when asked) and filter a received cloud (module docstring).

    Args:
        points: The received cloud, shape (N, 3), metres, finite (validated).
        up: Unit up direction, shape (3,).
        cloud_filter: ``robust`` or ``none``.
        segment: ``none`` or ``auto``.
        object_hint: A point near the wanted object, shape (3,), metres (``segment="auto"``).
        min_points: The smallest cluster that can be an object.

    Returns:
        The kept points, their rows, the other clusters' points and the counts (``estimator``
        still ``min_max``; the box fit reports its own).

    Raises:
        NoObjectFoundError: ``segment="auto"`` and no cluster of ``min_points`` points.
        InvalidInputError: an unknown option.
    """
    if cloud_filter not in ("robust", "none"):
        raise InvalidInputError(f"cloud_filter must be 'robust' or 'none', got {cloud_filter!r}", field="cloud_filter")
    if segment not in ("none", "auto"):
        raise InvalidInputError(f"segment must be 'none' or 'auto', got {segment!r}", field="segment")
    received = points.shape[0]
    rows = np.arange(received, dtype=np.int64)
    plane: SupportPlane | None = None
    support = other = 0
    clusters = 1
    scene = np.zeros((0, 3))
    if segment == "auto":
        plane = find_support_plane(points, up)
        if plane is not None:
            above = points @ plane.normal - plane.offset >= SUPPORT_BAND
            support = int(received - np.count_nonzero(above))
            rows = rows[above]
        labels = cluster_labels(take_rows(points, rows))
        sizes = np.bincount(labels[labels >= 0]) if np.any(labels >= 0) else np.zeros(0, dtype=np.int64)
        big = np.flatnonzero(sizes >= min_points)
        clusters = int(big.shape[0])
        if clusters == 0:
            raise NoObjectFoundError(
                f"no object found in the scene: no cluster of at least {min_points} points above "
                f"{'the support plane' if plane is not None else 'the cloud'}; send a crop that shows the object, "
                "or segment=none if the cloud is one object",
                field="points",
            )
        if object_hint is not None:
            hint = np.asarray(object_hint, dtype=np.float64)
            dist = np.linalg.norm(take_rows(points, rows) - hint, axis=1)
            nearest = np.array([dist[labels == c].min() for c in big])
            chosen = int(big[int(np.argmin(nearest))])
        else:
            chosen = int(big[int(np.argmax(sizes[big]))])
        in_cluster = labels == chosen
        scene = take_rows(points, rows[~in_cluster & (labels >= 0)])
        other = int(rows.shape[0] - np.count_nonzero(in_cluster))
        rows = rows[in_cluster]
    outliers = 0
    spacing = None
    if cloud_filter == "robust":
        candidates = points if rows.shape[0] == received else take_rows(points, rows)  # nothing removed yet: no copy
        density = neighbourhood_density(candidates)
        out = density_outliers(density)
        out |= detached_pieces(density, ~out)
        out |= off_footprint(candidates, up, density, ~out)
        outliers = int(np.count_nonzero(out))
        rows = rows[~out]
        spacing = density.spacing
    report = CloudReport(
        kept=int(rows.shape[0]),
        outliers=outliers,
        support=support,
        other=other,
        clusters=clusters,
        cloud_filter=cloud_filter,
        segment=segment,
        estimator="min_max",
        support_plane=plane,
    )
    kept = points if rows.shape[0] == received else take_rows(points, rows)  # nothing removed: no copy
    return Conditioned(kept, rows, scene, report, spacing)
