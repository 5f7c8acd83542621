"""Wire schemas (pydantic) of the requests and responses the service and the CLI accept.

These are the JSON bodies; domain types live in :mod:`screwmetric`. Unknown fields are refused
(DESIGN.md section 9). Frames: everything in a metric request is in the object frame {O}. The
shared base is :mod:`service.wire_base`, the metric endpoint's schemas :mod:`service.metric_schemas`
(both re-exported here).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field

from service.metric_schemas import EnvForceOut, FingerForceOut, ForcesOut, MetricRequest, MetricResponse
from service.wire_base import DEFAULTS as _DEFAULTS
from service.wire_base import EnvContactIn, Vec3, WireModel

__all__ = [
    "EnvContactIn",
    "EnvForceOut",
    "FingerForceOut",
    "ForcesOut",
    "MetricRequest",
    "MetricResponse",
    "Vec3",
    "WireModel",
]


# --- planning --------------------------------------------------------------------------------

Vec4 = Annotated[list[float], Field(min_length=4, max_length=4)]
Mat4 = Annotated[list[Vec4], Field(min_length=4, max_length=4)]
Mat3 = Annotated[list[Vec3], Field(min_length=3, max_length=3)]


class ScrewIn(WireModel):
    """The task screw in the request frame: ``{axis, point}`` or ``{l, m}`` (DESIGN.md section 3)."""

    axis: Vec3 | None = Field(None, description="Unit direction l (with point).")
    point: Vec3 | None = Field(None, description="Any point on the axis, metres (with axis).")
    l: Vec3 | None = Field(None, description="Unit direction (with m).")
    m: Vec3 | None = Field(None, description="Moment p x l, metres (with l).")


class ScrewSegmentIn(ScrewIn):
    """One segment of a sequence: a screw, the turn about it, and its environment contacts."""

    angle: float = Field(description="Turn about the screw, radians (right-hand rule; negative: the other way).")
    env_contacts: list[EnvContactIn] = Field(
        default_factory=list,
        description="Environment contacts during this segment, request frame, where they are at its start.",
    )


class LoadIn(WireModel):
    """The object's mass and centre of mass, and a task load the world applies, request frame."""

    mass: float = Field(_DEFAULTS.mass, ge=0, description="Object mass, kg.")
    com: Vec3 | None = Field(None, description="Centre of mass, metres (default: the box centre).")
    force: Vec3 = Field(default_factory=lambda: [0.0] * 3, description="Force on the object in the task, N.")
    point: Vec3 | None = Field(None, description="Where the force acts, metres (default: the centre of mass).")
    torque: Vec3 = Field(default_factory=lambda: [0.0] * 3, description="A pure torque (e.g. -tau_r l), N m.")


class ContactIn(WireModel):
    """The metric's contact model: what the fingers and the table can do (defaults: DESIGN.md's)."""

    mu: float = Field(_DEFAULTS.mu, gt=0, description="Finger-object friction coefficient.")
    mu_env: float = Field(_DEFAULTS.mu_env, gt=0, description="Object-environment (table) friction coefficient.")
    e_r: float = Field(_DEFAULTS.e_r, gt=0, description="Soft-finger torsion radius, metres.")
    f_max: float = Field(_DEFAULTS.f_max, gt=0, description="Largest normal force per finger (the grasp force), N.")


class GripperIn(WireModel):
    """A parallel-jaw gripper: a shipped description by name, with any lengths given over it.

    ``name`` is ``franka_panda_hand`` (the default), ``robotiq_2f_85`` or ``robotiq_2f_140``
    (docs/planner.md), or a name of your own with every length given (an inline description).
    Lengths in metres, in the TCP frame; a length left out is the named description's.
    """

    name: str = "franka_panda_hand"
    max_opening: float | None = Field(None, gt=0, description="Largest distance between the fingers' inner faces.")
    finger_depth: float | None = Field(None, gt=0, description="How far the fingers reach in front of the palm.")
    finger_tip: float | None = Field(None, gt=0, description="How far the fingertips extend past the TCP.")
    finger_width: float | None = Field(None, gt=0, description="Finger size along the TCP's x axis.")
    finger_thickness: float | None = Field(None, gt=0, description="Finger size along the closing axis.")
    palm_length: float | None = Field(None, gt=0, description="Palm size along the closing axis.")
    palm_width: float | None = Field(None, gt=0, description="Palm size along x.")
    palm_height: float | None = Field(None, gt=0, description="Palm size along the approach (flange to palm face).")
    tcp_offset: float | None = Field(None, gt=0, description="Flange to TCP along the approach.")
    clearance: float | None = Field(None, gt=0, description="Opening beyond the object's width, per side.")


#: The heavy parts a plan response leaves out unless ``include`` names them.
IncludePart = Literal["grid", "region_points", "point_scores"]
#: Every part ``include`` can name, in the order the response lists them.
INCLUDE_PARTS: tuple[IncludePart, ...] = ("grid", "region_points", "point_scores")


class TaskParams(WireModel):
    """What every request about one object's cloud gives: its frame, the task, conditioning, the hand, the physics."""

    frame_id: str = Field("base", description="Name of the request frame; poses are returned in it.")
    screw: ScrewIn | None = Field(None, description="The task screw (one segment); give it or screws.")
    screws: list[ScrewSegmentIn] | None = Field(
        None,
        description="A task as a sequence of screw motions, each screw in the request frame as it is at the start "
        "(it moves with the object through the earlier segments); give it or screw.",
    )
    up: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 1.0], description="Up in the request frame.")
    cloud_filter: Literal["robust", "none"] = Field(
        "robust",
        description="robust: drop statistical outliers and fit the box faces with a model of the sensor noise; "
        "none: every point counts and the box is min/max.",
    )
    segment: Literal["none", "auto"] = Field(
        "none",
        description="none: the cloud is one object; auto: a scene crop (drop the support plane, cluster the rest, "
        "keep the cluster nearest object_hint, else the largest).",
    )
    object_hint: Vec3 | None = Field(
        None, description="A point near the wanted object, request frame, metres (with segment=auto)."
    )
    bbox_method: Literal["gravity", "minimal", "pca"] = "gravity"
    env_contacts: list[EnvContactIn] = Field(default_factory=list, description="Environment contacts, request frame.")
    gripper: GripperIn = Field(default_factory=GripperIn)
    load: LoadIn | None = Field(
        None,
        description="The object's mass, centre of mass and task load (default: 0.5 kg at the box centre, no load); "
        "a plan with one is scored by the exact SOCP.",
    )
    contact: ContactIn | None = Field(
        None,
        description="The metric's contact model (finger and table friction, torsion radius, the grasp force; "
        "default: DESIGN.md's 0.3, 0.4, 0.01 m, 30 N); outside the network's training envelope the plan is "
        "scored by the exact SOCP.",
    )


class PlanParams(TaskParams):
    """Plan parameters (everything of a plan request but the points)."""

    stamp_ns: int = Field(
        0,
        ge=0,
        description="When the cloud was seen, nanoseconds (a PointCloud2 body's header.stamp): the stamp of the "
        "poses answered with format=ros (0: none, tf2's 'latest').",
    )
    format: Literal["screwgrasp", "ros"] = Field(
        "screwgrasp",
        description="ros: the answer's ros holds the poses as geometry_msgs/PoseStamped and moveit_msgs/Grasp "
        "(JSON, HTTP and the CLI; gRPC answers typed poses and refuses it).",
    )
    grid_pitch: float = Field(0.01, ge=0.001, le=0.1, description="Grid spacing, metres.")
    threshold: float = Field(0.7, gt=0, le=1, description="Region threshold relative to the best occupied cell.")
    max_poses: int = Field(10, ge=1, le=200)
    scorer: Literal["network", "socp"] = "network"
    heuristic: Literal["cells", "random"] = "cells"
    certify: bool = False
    rerank: int = Field(
        32,
        ge=0,
        le=200,
        description="Solve the exact SOCP at the network's best rerank cells of the region and try their poses first, "
        "in the order of their eta (0: the network's order alone).",
    )
    include: list[IncludePart] = Field(
        default_factory=list,
        description="Heavy parts of the response to add (the default answer is lean): grid (every cell of every "
        "face pair), region_points (the region's point indices and scores), point_scores (every received point's "
        "score).",
    )


def plan_option_names(kind: Literal["scalar", "vector", "list"]) -> frozenset[str]:
    """The plan parameters of one kind, read off :class:`PlanParams`'s schema (the one definition).

    ``scalar``: one string, number or boolean (a query parameter as it is); ``vector``: three
    numbers (``x,y,z`` in a query); ``list``: a list of names (``a,b`` in a query). The rest
    (``screw``, ``env_contacts``, ``gripper``) are objects.
    """
    scalar_types = ("string", "number", "integer", "boolean")
    names = set()
    for name, prop in PlanParams.model_json_schema()["properties"].items():
        options = prop.get("anyOf", [prop])
        scalar = any(o.get("type") in scalar_types for o in options)
        vector = any(o.get("type") == "array" and o.get("items", {}).get("type") == "number" for o in options)
        listed = any(o.get("type") == "array" and o.get("items", {}).get("type") == "string" for o in options)
        if (kind == "scalar" and scalar) or (kind == "vector" and vector) or (kind == "list" and listed):
            names.add(name)
    return frozenset(names)


class PlanRequest(PlanParams):
    """``POST /v1/plan`` with a JSON body: the cloud as ``points`` [[x, y, z], ...] in metres."""

    points: list[Vec3]


class PoseFrameOut(WireModel):
    """A rigid frame: position, quaternion (x, y, z, w) and the 4x4 matrix."""

    position: Vec3
    quaternion_xyzw: Vec4
    matrix: Mat4


class BoundingBoxOut(WireModel):
    """The cloud's box in the request frame (rotation columns are the box axes)."""

    method: str
    center: Vec3
    rotation: Mat3
    extents: Vec3


class ContactFacesOut(WireModel):
    """A candidate pair of contact faces."""

    index: int
    normal: Vec3 = Field(description="The faces' normal (y of their object frame), request frame.")
    width: float = Field(description="Distance between the faces, metres.")
    grid_shape: list[int]
    object_frame: PoseFrameOut


class GridCellOut(WireModel):
    """A grid cell: its indices on its face pair, normalised score, occupancy and centre."""

    faces: int
    ci: int
    cj: int
    score: float
    occupied: bool
    center: Vec3


class RegionOut(WireModel):
    """The ideal grasping region: a summary, and its points when ``include`` has ``region_points``."""

    count: int = Field(description="Points in the region.")
    score_min: float = Field(description="Lowest score of a region point (normalised, 0-1).")
    score_max: float = Field(description="Highest score of a region point (normalised, 0-1).")
    centroid: Vec3 = Field(description="Mean of the region's points, request frame, metres.")
    indices: list[int] = Field(
        default_factory=list, description="Indices into the request's points (empty unless include has region_points)."
    )
    scores: list[float] = Field(default_factory=list, description="Their scores (as indices).")


class PoseChecksOut(WireModel):
    """What the poses step tried, and why it dropped the candidates it dropped.

    A candidate is a grasp centre with one approach face; a dropped one counts at the first check
    it fails (too_wide, too_deep, below_support, collides), so candidates = too_wide + too_deep +
    below_support + collides + feasible.
    """

    centres: int = Field(description="Grasp centres tried: occupied cells above the region's cut (or region points).")
    steep: int = Field(description="Of them, where the measured surface leans past the pads' friction cone: not tried.")
    candidates: int = Field(description="(centres - steep) x 3 centre and approach pairs checked.")
    too_wide: int = Field(description="The opening needed past the measured surface exceeds the hand's.")
    too_deep: int = Field(description="The fingers do not reach the grasp centre through that face.")
    below_support: int = Field(description="The hand would reach below the support plane (the box's bottom).")
    collides: int = Field(description="The hand meets points of the object or of the scene's other objects.")
    feasible: int = Field(description="Passed every check.")
    returned: int = Field(description="Poses answered: min(feasible, max_poses).")


class PoseOut(WireModel):
    """A ranked TCP pose in the request frame."""

    rank: int
    score: float
    position: Vec3
    quaternion_xyzw: Vec4
    matrix: Mat4
    pregrasp_position: Vec3
    pregrasp_quaternion_xyzw: Vec4
    approach: Vec3
    closing: Vec3
    width: float
    contacts: list[Vec3]
    approach_face: str
    faces: int
    certificate: MetricResponse | None = None
    eta: float | None = Field(
        None, description="Exact SOCP eta of the pose's cell contacts, N m, where the re-rank solved it."
    )


class SupportPlaneOut(WireModel):
    """The support plane conditioning removed (``segment=auto``), request frame."""

    normal: Vec3 = Field(description="Unit normal pointing up (normal . up > 0).")
    offset: float = Field(description="normal . x = offset on the plane, metres.")
    points: int = Field(description="Points removed with the plane (inliers, below it and just above it).")


class CloudReportOut(WireModel):
    """What cloud conditioning kept and removed (received = kept + outliers + support + other)."""

    received: int = Field(description="Points in the request.")
    kept: int = Field(description="Points the box, the region and the poses are built on.")
    outliers: int = Field(description="Removed by the statistical filter (cloud_filter=robust).")
    support: int = Field(description="Removed as the support plane (segment=auto).")
    other: int = Field(description="Points of other clusters, or of clusters too small to be an object.")
    clusters: int = Field(description="Clusters of at least min_points points found (1 with segment=none).")
    cloud_filter: str = Field(description="robust or none.")
    segment: str = Field(description="none or auto.")
    estimator: str = Field(description="How the box extents were estimated: edge_fit or min_max.")
    noise_m: float | None = Field(description="Depth noise the edge fit estimated, metres; null with min_max.")
    support_plane: SupportPlaneOut | None = Field(description="The support plane removed, if any.")


class SegmentOut(WireModel):
    """How one segment of a sequence scored the grid."""

    index: int
    object_pose: PoseFrameOut = Field(description="T_request,O at the segment's start (moved by the earlier ones).")
    scorer: str
    scorer_reason: str | None = None
    region_cells: int = Field(description="Occupied cells in the segment's region.")
    turn_angles: list[float] = Field(
        description="Where along its turn the segment was scored, radians from its start: [0] at its start alone; "
        "a turn that tilts gravity in the object's frame every 30 degrees and at its end (the least eta of them)."
    )


class SequenceGraspOut(WireModel):
    """One grasp of a sequence's plan: it serves segments first..last (inclusive)."""

    first: int
    last: int
    object_pose: PoseFrameOut = Field(description="T_request,O where the grasp is taken.")
    set_down_pose: PoseFrameOut | None = Field(
        None, description="T_request,O where the object is set down for the next grasp (null for the last)."
    )
    region_cells: int = Field(description="Occupied cells in every region of its segments.")
    poses: list[PoseOut] = Field(description="Ranked poses, request frame, at object_pose.")
    pose_checks: PoseChecksOut = Field(description="What was tried for these poses, and why the rest were dropped.")


class SequenceOut(WireModel):
    """The plan of a sequence of screws: each segment, and the fewest grasps that serve them in order."""

    segments: list[SegmentOut]
    grasps: list[SequenceGraspOut]
    single_grasp: bool = Field(description="One grasp serves every segment.")
    regrasps: int = Field(description="Grasps after the first (len(grasps) - 1).")


class PlanResponse(WireModel):
    """``POST /v1/plan`` response and ``screwgrasp plan --json`` output (DESIGN.md section 8)."""

    frame_id: str
    conventions: dict[str, str]
    object_frame: PoseFrameOut
    bounding_box: BoundingBoxOut
    contact_faces: list[ContactFacesOut]
    include: list[IncludePart] = Field(description="The heavy parts this response holds (the request's include).")
    grid: list[GridCellOut] = Field(description="Every cell of every face pair (empty unless include has grid).")
    region: RegionOut
    point_scores: list[float] = Field(
        description="Every received point's score, its best cell's (normalised, 0-1), -1 where conditioning removed "
        "the point (empty unless include has point_scores)."
    )
    cloud: CloudReportOut
    poses: list[PoseOut]
    pose_checks: PoseChecksOut = Field(description="What the poses step tried, and why it dropped the rest.")
    gripper: dict[str, float | str]
    scorer: str
    scorer_reason: str | None = Field(
        None,
        description="Why the exact SOCP scored the plan although the network was asked for (outside its "
        "training envelope); null otherwise.",
    )
    model: str
    timing_ms: dict[str, float]
    sequence: SequenceOut | None = Field(
        None, description="With screws: the sequence's plan (region and poses above are its first grasp's)."
    )
    ros: dict[str, Any] | None = Field(
        None,
        description="With format=ros: {poses: [geometry_msgs/PoseStamped], grasps: [moveit_msgs/Grasp]} in the "
        "request frame, stamped stamp_ns (docs/service.md).",
    )


class CloudIn(WireModel):
    """A cloud packed as little-endian float32 x, y, z triples, base64-encoded (12 bytes a point)."""

    encoding: Literal["float32-le-base64"] = "float32-le-base64"
    count: int = Field(ge=0, description="Number of points (the decoded length is 12 * count bytes).")
    data: str = Field(description="base64 of the packed float32 triples, metres, in the trial's frame.")
