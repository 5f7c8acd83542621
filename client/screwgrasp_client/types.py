"""Typed results of the service, with numpy arrays for vectors and poses (request frame, metres)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal, cast

import numpy as np
from numpy.typing import NDArray

from screwgrasp_client.pose_checks import PoseChecks

Array = NDArray[np.float64]


@dataclass(frozen=True)
class MetricResult:
    """The SOCP metric of one contact pair.

    Attributes:
        eta: Largest net moment about the task direction, N m; ``None`` unless feasible.
        status: ``optimal``, ``infeasible``, ...
        finger_forces: Shape (2, 3), N, or ``None``.
        finger_torsions: Shape (2,), N m, or ``None``.
        env_forces: Shape (K, 3), N, or ``None``.
    """

    eta: float | None
    status: str
    finger_forces: Array | None = None
    finger_torsions: Array | None = None
    env_forces: Array | None = None

    @classmethod
    def from_json(cls, body: dict[str, Any]) -> MetricResult:
        """Parse ``{"eta", "status", "forces"}``."""
        forces = body.get("forces")
        if not forces:
            return cls(body.get("eta"), body["status"])
        fingers = forces["fingers"]
        return cls(
            body.get("eta"),
            body["status"],
            np.array([f["force"] for f in fingers], dtype=np.float64),
            np.array([f["torsion"] for f in fingers], dtype=np.float64),
            np.array([e["force"] for e in forces["env"]], dtype=np.float64).reshape(-1, 3),
        )


@dataclass(frozen=True)
class Pose:
    """A ranked TCP pose (z = approach, y = closing) in the request frame.

    Attributes:
        rank: 1 for the best.
        score: The cell score that ranks it, in [0, 1].
        matrix: ``T_request,TCP``, shape (4, 4).
        position: Shape (3,), metres.
        quaternion_xyzw: Shape (4,).
        pregrasp_position: Shape (3,), metres (backed off along the approach).
        pregrasp_quaternion_xyzw: Shape (4,).
        approach: Unit approach direction, shape (3,).
        closing: Unit closing direction, shape (3,).
        width: Opening before closing, metres.
        contacts: The finger contacts, shape (2, 3), metres.
        approach_face: ``+z``, ``+x`` or ``-x`` of the object frame.
        certificate: The SOCP at the contacts when ``certify`` was asked.
        eta: The exact SOCP eta of its cell's contacts, N m, where the re-rank (``rerank``)
            solved it; ``None`` otherwise.
    """

    rank: int
    score: float
    matrix: Array
    position: Array
    quaternion_xyzw: Array
    pregrasp_position: Array
    pregrasp_quaternion_xyzw: Array
    approach: Array
    closing: Array
    width: float
    contacts: Array
    approach_face: str
    certificate: MetricResult | None = None
    eta: float | None = None

    @property
    def pregrasp_matrix(self) -> Array:
        """The pre-grasp pose as a 4x4 matrix."""
        out = self.matrix.copy()
        out[:3, 3] = self.pregrasp_position
        return out

    @classmethod
    def from_json(cls, body: dict[str, Any]) -> Pose:
        """Parse one entry of ``poses``."""
        cert = body.get("certificate")
        return cls(
            rank=int(body["rank"]),
            score=float(body["score"]),
            matrix=np.asarray(body["matrix"], dtype=np.float64).reshape(4, 4),
            position=np.asarray(body["position"], dtype=np.float64),
            quaternion_xyzw=np.asarray(body["quaternion_xyzw"], dtype=np.float64),
            pregrasp_position=np.asarray(body["pregrasp_position"], dtype=np.float64),
            pregrasp_quaternion_xyzw=np.asarray(body["pregrasp_quaternion_xyzw"], dtype=np.float64),
            approach=np.asarray(body["approach"], dtype=np.float64),
            closing=np.asarray(body["closing"], dtype=np.float64),
            width=float(body["width"]),
            contacts=np.asarray(body["contacts"], dtype=np.float64).reshape(2, 3),
            approach_face=str(body["approach_face"]),
            certificate=None if cert is None else MetricResult.from_json(cert),
            eta=None if body.get("eta") is None else float(body["eta"]),
        )


#: The plan option ``cloud_filter``.
CloudFilter = Literal["robust", "none"]
#: The plan option ``segment``.
Segment = Literal["none", "auto"]
#: How the service estimated the box's extents.
Estimator = Literal["edge_fit", "min_max"]


@dataclass(frozen=True)
class SupportPlane:
    """The support plane the service removed (``segment="auto"``), request frame."""

    #: Unit normal, pointing up, shape (3,).
    normal: Array
    #: ``normal . x = offset`` on the plane, metres.
    offset: float
    #: Points removed with the plane.
    points: int


@dataclass(frozen=True)
class CloudReport:
    """What the service's cloud conditioning kept and removed: ``received = kept + outliers + support + other``."""

    #: Points in the request.
    received: int
    #: Points the box, the region and the poses are built on.
    kept: int
    #: Removed by the statistical filter (``cloud_filter="robust"``).
    outliers: int
    #: Removed as the support plane (``segment="auto"``).
    support: int
    #: Points of other clusters, or of clusters too small to be an object.
    other: int
    #: Clusters found (1 with ``segment="none"``).
    clusters: int
    #: The filter that ran.
    cloud_filter: CloudFilter
    #: The segmentation that ran.
    segment: Segment
    #: How the box extents were estimated.
    estimator: Estimator
    #: The depth noise the edge fit estimated, metres; ``None`` with ``min_max``.
    noise_m: float | None = None
    #: The support plane removed, or ``None``.
    support_plane: SupportPlane | None = None

    @classmethod
    def from_json(cls, body: dict[str, Any]) -> CloudReport:
        """Parse the ``cloud`` of a plan response."""
        plane = body.get("support_plane")
        noise = body.get("noise_m")
        counts = {name: int(body[name]) for name in ("received", "kept", "outliers", "support", "other", "clusters")}
        return cls(
            **counts,
            cloud_filter=cast(CloudFilter, str(body["cloud_filter"])),
            segment=cast(Segment, str(body["segment"])),
            estimator=cast(Estimator, str(body["estimator"])),
            noise_m=None if noise is None else float(noise),
            support_plane=None
            if plane is None
            else SupportPlane(
                normal=np.asarray(plane["normal"], dtype=np.float64),
                offset=float(plane["offset"]),
                points=int(plane["points"]),
            ),
        )


@dataclass(frozen=True)
class SegmentPlan:
    """How one segment of a sequence scored the grid.

    Its place (``index``, 0 first), ``object_pose`` (``T_request,O`` at its start, (4, 4)),
    ``scorer``, ``scorer_reason`` (why the exact SOCP scored it), ``region_cells`` and
    ``turn_angles`` (where along its turn it was scored, radians from its start; ``(0,)``: the
    start alone).
    """

    index: int
    object_pose: Array
    scorer: str
    scorer_reason: str | None
    region_cells: int
    turn_angles: tuple[float, ...] = (0.0,)

    @classmethod
    def from_json(cls, body: dict[str, Any]) -> SegmentPlan:
        """Parse one ``sequence.segments`` entry."""
        return cls(
            int(body["index"]),
            np.asarray(body["object_pose"]["matrix"], dtype=np.float64),
            str(body["scorer"]),
            body.get("scorer_reason"),
            int(body["region_cells"]),
            tuple(float(a) for a in body.get("turn_angles") or (0.0,)),
        )


@dataclass(frozen=True)
class SequenceGrasp:
    """One grasp of a sequence's plan, serving segments ``first`` to ``last`` (inclusive).

    Attributes:
        first, last: The first and the last segment it serves.
        object_pose: ``T_request,O`` where the grasp is taken, shape (4, 4).
        set_down_pose: ``T_request,O`` where the object is set down for the next grasp, shape
            (4, 4); ``None`` for the last grasp.
        region_cells: Occupied cells in every region of its segments.
        poses: Ranked poses, request frame, at ``object_pose``.
        pose_checks: What was tried for them and why the rest were dropped (``None``: a service
            that does not say).
    """

    first: int
    last: int
    object_pose: Array
    set_down_pose: Array | None
    region_cells: int
    poses: list[Pose]
    pose_checks: PoseChecks | None = None

    @classmethod
    def from_json(cls, body: dict[str, Any]) -> SequenceGrasp:
        """Parse one ``sequence.grasps`` entry."""
        down = body.get("set_down_pose")
        return cls(
            int(body["first"]),
            int(body["last"]),
            np.asarray(body["object_pose"]["matrix"], dtype=np.float64),
            None if down is None else np.asarray(down["matrix"], dtype=np.float64),
            int(body["region_cells"]),
            [Pose.from_json(p) for p in body["poses"]],
            _pose_checks(body),
        )


@dataclass(frozen=True)
class SequencePlan:
    """The plan of a sequence of screws: each segment, and the fewest grasps serving them in order.

    Attributes:
        segments: Each segment's scoring.
        grasps: The grasps, in order.
        single_grasp, regrasps: One grasp serves every segment; grasps after the first.
    """

    segments: list[SegmentPlan]
    grasps: list[SequenceGrasp]
    single_grasp: bool
    regrasps: int

    @classmethod
    def from_json(cls, body: dict[str, Any]) -> SequencePlan:
        """Parse a plan response's ``sequence``."""
        return cls(
            [SegmentPlan.from_json(s) for s in body["segments"]],
            [SequenceGrasp.from_json(g) for g in body["grasps"]],
            bool(body["single_grasp"]),
            int(body["regrasps"]),
        )


@dataclass(frozen=True)
class PlanResult:
    """A plan: ranked poses, the grasping region and the box, in the request frame.

    Attributes:
        frame_id: The request frame's name.
        poses: Ranked poses, best first.
        region_count: Points in the ideal grasping region.
        region_score_range: The lowest and highest score of a region point (normalised, 0-1).
        region_centroid: The mean of the region's points, shape (3,), metres.
        region_indices: Indices of the request's points in the region (empty unless the plan's
            ``include`` had ``region_points``).
        region_scores: Their scores (as ``region_indices``).
        point_scores: Every received point's score, -1 where the service's conditioning removed it
            (empty unless ``include`` had ``point_scores``).
        include: The heavy parts the answer holds (``grid``, ``region_points``, ``point_scores``).
        box_center: Bounding-box centre, shape (3,).
        box_rotation: Box axes as columns, shape (3, 3).
        box_extents: Box sizes, shape (3,).
        object_frame: ``T_request,O``, shape (4, 4).
        cloud: What cloud conditioning kept and removed, and the box estimator.
        scorer: ``network`` or ``socp``: what scored the grid.
        scorer_reason: Why the exact SOCP scored it although the network was asked for (the
            request lay outside the network's training envelope); ``None`` otherwise.
        model: The network (or ``socp``) that scored the grid.
        timing_ms: The service's stage timings.
        sequence: The sequence's plan when the request gave ``screws`` (``poses`` and the region
            are then its first grasp's), else ``None``.
        pose_checks: What the service's poses step tried, and why it dropped the rest (why
            ``poses`` is short or empty); ``None`` from a service that does not say.
        ros: With ``format="ros"``: ``{"poses": [geometry_msgs/PoseStamped], "grasps":
            [moveit_msgs/Grasp]}`` as JSON-shaped dicts (``rclpy``'s message fields), else ``None``.
        raw: The whole response body.
    """

    frame_id: str
    poses: list[Pose]
    region_count: int
    region_score_range: tuple[float, float]
    region_centroid: Array
    region_indices: NDArray[np.int64]
    region_scores: Array
    point_scores: Array
    include: tuple[str, ...]
    box_center: Array
    box_rotation: Array
    box_extents: Array
    object_frame: Array
    cloud: CloudReport
    scorer: str
    scorer_reason: str | None
    model: str
    timing_ms: dict[str, float]
    sequence: SequencePlan | None = None
    pose_checks: PoseChecks | None = None
    ros: dict[str, Any] | None = None
    raw: dict[str, Any] = field(default_factory=dict, repr=False)

    @classmethod
    def from_json(cls, body: dict[str, Any]) -> PlanResult:
        """Parse the response body of ``POST /v1/plan``."""
        box, region = body["bounding_box"], body["region"]
        return cls(
            frame_id=body["frame_id"],
            poses=[Pose.from_json(p) for p in body["poses"]],
            region_count=int(region["count"]),
            region_score_range=(float(region["score_min"]), float(region["score_max"])),
            region_centroid=np.asarray(region["centroid"], dtype=np.float64),
            region_indices=np.asarray(region["indices"], dtype=np.int64),
            region_scores=np.asarray(region["scores"], dtype=np.float64),
            point_scores=np.asarray(body["point_scores"], dtype=np.float64),
            include=tuple(body["include"]),
            box_center=np.asarray(box["center"], dtype=np.float64),
            box_rotation=np.asarray(box["rotation"], dtype=np.float64),
            box_extents=np.asarray(box["extents"], dtype=np.float64),
            object_frame=np.asarray(body["object_frame"]["matrix"], dtype=np.float64),
            cloud=CloudReport.from_json(body["cloud"]),
            scorer=str(body["scorer"]),
            scorer_reason=body.get("scorer_reason"),
            model=body["model"],
            timing_ms=dict(body["timing_ms"]),
            sequence=None if body.get("sequence") is None else SequencePlan.from_json(body["sequence"]),
            pose_checks=_pose_checks(body),
            ros=body.get("ros"),
            raw=body,
        )


def _pose_checks(body: dict[str, Any]) -> PoseChecks | None:
    """``body["pose_checks"]`` parsed, ``None`` where the body has none."""
    checks = body.get("pose_checks")
    return None if checks is None else PoseChecks.from_json(checks)
