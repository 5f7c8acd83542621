"""Planner steps 1-2: the received cloud validated, conditioned and boxed, the object a plan and a score share.

``object_cloud(points, options, lap) -> ObjectCloud`` validates the cloud, conditions it
(:mod:`screwmetric.geometry.conditioning`: outliers, and with ``segment="auto"`` the support plane
and the other clusters), fits the box (gravity-aligned by default, extents by the edge fit when
``cloud_filter="robust"``) and stands it on the support plane when one was found. A plan then
builds its face pairs and grids on it (:func:`~service.planner.faces.prepare`); a score closes the
fingers of given grasps on it (:mod:`service.planner.rescore`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from screwmetric.errors import InvalidInputError, RequestTimeoutError
from screwmetric.geometry.cloud import check_spans_volume, validate_points
from screwmetric.geometry.conditioning import CloudReport, condition_cloud
from screwmetric.geometry.obb import OrientedBox, fit_box
from screwmetric.geometry.segmentation import SupportPlane
from service.planner.types import PlanOptions

Array = NDArray[np.float64]

#: A support plane at most this far below the fitted box's bottom is where the object stands, metres.
SUPPORT_GAP = 0.02


@dataclass(frozen=True)
class ObjectCloud:
    """The object's conditioned cloud and its box, request frame.

    Attributes:
        points: The kept points, shape (M, 3), metres.
        indices: Their rows in the received cloud, shape (M,).
        received: Points in the request.
        up: The request's up, a unit vector, shape (3,).
        box: The box of the kept points, standing on the support plane when one was found.
        cloud: What conditioning kept and removed, and the box estimator.
        scene: Points of the scene's other objects (``segment="auto"``), shape (K, 3), metres.
    """

    points: Array
    indices: NDArray[np.int64]
    received: int
    up: Array
    box: OrientedBox
    cloud: CloudReport
    scene: Array


def check_deadline(deadline: float | None, stage: str) -> None:
    """Stop a request whose ``deadline`` (a ``time.monotonic()`` time, or ``None``) has passed.

    Raises:
        RequestTimeoutError: past the deadline; ``stage`` is the one just finished.
    """
    if deadline is not None and time.monotonic() > deadline:
        raise RequestTimeoutError(
            f"the plan ran past its deadline (stopped after the {stage!r} stage); "
            "send a smaller cloud or a coarser grid, or allow more time"
        )


class StageClock:
    """A request's stage timings: ``lap(stage)`` adds the time since the last lap to ``stage`` (ms).

    Each lap also stops the request past its ``deadline`` (:func:`check_deadline`); ``total()``
    is the timings with the time since the clock started as ``total``.
    """

    def __init__(self, deadline: float | None) -> None:
        self.deadline = deadline
        self.start = self.tick = time.perf_counter()
        self.timing: dict[str, float] = {}

    def add(self, stages: dict[str, float]) -> None:
        """Timings measured elsewhere (a setup's stages); the next lap counts from now."""
        self.timing.update(stages)
        self.tick = time.perf_counter()

    def lap(self, stage: str) -> None:
        """Add the time since the last lap to ``stage``, then stop past the deadline."""
        now = time.perf_counter()
        self.timing[stage] = self.timing.get(stage, 0.0) + (now - self.tick) * 1e3
        self.tick = now
        check_deadline(self.deadline, stage)

    def total(self) -> dict[str, float]:
        """The timings and their ``total``, ms."""
        return {**self.timing, "total": (time.perf_counter() - self.start) * 1e3}


def _stand_on(box: OrientedBox, plane: SupportPlane | None, up: Array) -> OrientedBox:
    """The box with its bottom moved down onto the support plane it stands on.

    The support's points are removed with a band above the plane (table noise, mask bleed), so
    the object's lowest millimetres go with them; an object found standing on the plane reaches
    down to it. A plane more than :data:`SUPPORT_GAP` below the box is not what it stands on.
    """
    if plane is None:
        return box
    k = int(np.argmax(np.abs(box.rotation.T @ up)))
    axis = box.rotation[:, k] * np.sign(box.rotation[:, k] @ up)
    along = float(plane.normal @ axis)
    if along < 0.5:
        return box
    bottom = (plane.offset - float(plane.normal @ box.center)) / along  # plane along axis from the centre
    half = 0.5 * float(box.extents[k])
    if not (-half - SUPPORT_GAP <= bottom < -half):
        return box
    extents = box.extents.copy()
    extents[k] = half - bottom
    return OrientedBox(box.center + axis * 0.5 * (half + bottom), box.rotation, extents)


def object_cloud(points: NDArray[np.floating[Any]], opts: PlanOptions, lap: Callable[[str], None]) -> ObjectCloud:
    """Steps 1-2 (module docstring); ``lap(stage)`` is called after ``validate``, ``condition`` and ``box``.

    Raises:
        InvalidPointsError, DegenerateCloudError, NoObjectFoundError: the cloud cannot be boxed.
        InvalidInputError: a bad ``up`` (``field="up"``).
    """
    pts = validate_points(points, min_points=opts.min_points)
    check_spans_volume(pts)  # before conditioning, so a planar cloud is named as such
    up = np.asarray(opts.up, dtype=np.float64)
    if up.shape != (3,) or not np.all(np.isfinite(up)) or np.linalg.norm(up) < 1e-9:
        raise InvalidInputError(f"up must be a non-zero 3-vector, got {list(opts.up)}", field="up")
    up = up / np.linalg.norm(up)
    lap("validate")
    conditioned = condition_cloud(
        pts,
        up,
        cloud_filter=opts.cloud_filter,
        segment=opts.segment,
        object_hint=opts.object_hint,
        min_points=opts.min_points,
    )
    lap("condition")
    kept = conditioned.points
    fit = fit_box(
        kept, opts.bbox_method, up, "edge_fit" if opts.cloud_filter == "robust" else "min_max", conditioned.spacing
    )
    box = _stand_on(fit.box, conditioned.report.support_plane, up)
    cloud = replace(conditioned.report, estimator=fit.estimator, noise=fit.noise)
    lap("box")
    return ObjectCloud(kept, conditioned.indices, pts.shape[0], up, box, cloud, conditioned.scene)
