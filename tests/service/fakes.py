"""Hand-built planner results: the response converters tested without running the planner."""

from __future__ import annotations

import numpy as np

from screwmetric.geometry.conditioning import CloudReport
from screwmetric.geometry.obb import OrientedBox
from screwmetric.geometry.segmentation import SupportPlane
from service.planner.gripper import PANDA
from service.planner.types import ContactFaces, GraspPose, GridCell, GridCells, PlanResult, PoseChecks

#: A scene crop's report: outliers, a support plane and another cluster removed.
SCENE_REPORT = CloudReport(
    kept=3905,
    outliers=17,
    support=1203,
    other=75,
    clusters=2,
    cloud_filter="robust",
    segment="auto",
    estimator="edge_fit",
    noise=0.00093,
    support_plane=SupportPlane(normal=np.array([0.0, 0.6, 0.8]), offset=-0.012, points=1203),
)

#: A plain object cloud's report (no filter, no segmentation, min/max box: no noise, no plane).
PLAIN_REPORT = CloudReport(
    kept=500,
    outliers=0,
    support=0,
    other=0,
    clusters=1,
    cloud_filter="none",
    segment="none",
    estimator="min_max",
)


def plan_result(cloud: CloudReport = SCENE_REPORT) -> PlanResult:
    """A small but complete :class:`PlanResult` (one face pair, one cell, one pose) with ``cloud``."""
    box = OrientedBox(np.array([0.5, 0.1, 0.105]), np.eye(3), np.array([0.16, 0.06, 0.21]))
    pose = np.eye(4)
    pose[:3, 3] = [0.5, 0.1, 0.2]
    pre = pose.copy()
    pre[2, 3] += 0.1
    return PlanResult(
        bounding_box=box,
        object_frame=box.transform(),
        contact_faces=(ContactFaces(index=0, frame=box, width=0.06, grid_shape=(17, 22)),),
        grid=GridCells.of([GridCell(faces=0, ci=3, cj=4, score=0.9, occupied=True, center=np.array([0.5, 0.1, 0.2]))]),
        region_indices=np.array([1, 2, 3], dtype=np.int64),
        region_scores=np.array([0.9, 0.8, 0.75]),
        region_centroid=np.array([0.5, 0.1, 0.15]),
        point_scores=np.concatenate([[-np.inf], [0.9, 0.8, 0.75], np.full(cloud.received - 4, -np.inf)]),
        cloud=cloud,
        poses=(
            GraspPose(
                rank=1,
                score=0.9,
                matrix=pose,
                pregrasp_matrix=pre,
                approach=np.array([0.0, 0.0, 1.0]),
                closing=np.array([0.0, 1.0, 0.0]),
                width=0.07,
                contacts=np.array([[0.5, 0.07, 0.2], [0.5, 0.13, 0.2]]),
                approach_face="+z",
                faces=0,
            ),
        ),
        pose_checks=PoseChecks(
            centres=1,
            steep=0,
            candidates=3,
            too_wide=0,
            too_deep=1,
            below_support=0,
            collides=1,
            feasible=1,
            returned=1,
        ),
        gripper=PANDA,
        scorer="network",
        scorer_reason=None,
        model="v2",
        timing_ms={"total": 1.5},
    )
