"""Options and results of the planner (domain types; the wire schema lives in service/schemas)."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.conditioning import CloudReport
from screwmetric.geometry.obb import BoxMethod, OrientedBox
from screwmetric.geometry.pivot import EnvContact
from screwmetric.socp.problem import MetricParams
from screwmetric.socp.result import MetricResult
from service.planner.gripper import PANDA, Gripper
from service.planner.task import TaskLoad

Array = NDArray[np.float64]
Scorer = Literal["network", "socp"]
Heuristic = Literal["cells", "random"]
CloudFilter = Literal["robust", "none"]
#: Cells the exact re-rank solves by default: 32, the smallest k of docs/planner.md's measured
#: curve that meets issue #12's FGE@1 bars on the 400-trial protocol (98 % on seeds 0 and 1, every
#: object on at least 80 % of its trials), for about 1.7 ms of a plan; the executed pivot, pour and
#: screw tasks succeed as often as without it (docs/planner.md). 0 keeps the network's order alone.
DEFAULT_RERANK = 32
#: The most cells a plan may ask the re-rank to solve (a batch of 0.2 ms solves each).
MAX_RERANK = 200
Segment = Literal["none", "auto"]


@dataclass(frozen=True)
class PlanOptions:
    """Everything a plan request may set, with the defaults of DESIGN.md section 2.

    Attributes:
        up: Up direction in the request frame (gravity along -up).
        cloud_filter: ``robust`` (default: drop statistical outliers, fit the box faces with a
            model of the sensor noise) or ``none`` (every point counts, the box is min/max).
        segment: ``none`` (default: the cloud is one object) or ``auto`` (a scene crop: drop the
            support plane, cluster the rest, keep the cluster nearest ``object_hint`` or else
            the largest).
        object_hint: A point near the wanted object, request frame, metres (``segment=auto``).
        bbox_method: ``gravity`` (default), ``minimal`` or ``pca``.
        grid_pitch: Contact grid spacing, metres.
        threshold: Region threshold relative to the best occupied cell's score.
        max_poses: Most poses returned.
        gripper: The gripper (Panda by default).
        scorer: ``network`` (fast) or ``socp`` (exact, slow).
        heuristic: ``cells`` (cell centres) or ``random`` (random points of the region).
        certify: Solve the SOCP for every returned pose.
        rerank: Solve the SOCP at the network's best ``rerank`` cells of the region and try their poses
            first, in the order of their exact eta (0: the network's order alone).
        env_contacts: Environment point contacts, request frame.
        fit_margin: Extra room a face pair must leave inside the maximum opening, metres.
        pregrasp_distance: Back-off of the pre-grasp pose along the approach, metres.
        support_clearance: The hand must stay this far above the support plane, metres.
        collision_margin: Points within this distance of a hand box count as a collision, metres.
        collision_voxel: Voxel edge of the occupancy grid the collision checks query, metres.
        min_points: Smallest accepted cloud.
        seed: Seed of the ``random`` heuristic.
        params: SOCP parameters for ``scorer="socp"`` and for certificates.
        load: The object's mass, centre of mass and task load (request frame), or ``None`` for the
            design's 0.5 kg at the box centre and no load; each face pair takes it into its {O}.
    """

    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    cloud_filter: CloudFilter = "robust"
    segment: Segment = "none"
    object_hint: tuple[float, float, float] | None = None
    bbox_method: BoxMethod = "gravity"
    grid_pitch: float = 0.01
    threshold: float = 0.7
    max_poses: int = 10
    gripper: Gripper = PANDA
    scorer: Scorer = "network"
    heuristic: Heuristic = "cells"
    certify: bool = False
    rerank: int = DEFAULT_RERANK
    env_contacts: tuple[EnvContact, ...] = ()
    fit_margin: float = 0.005
    pregrasp_distance: float = 0.1
    support_clearance: float = 0.002
    collision_margin: float = 0.002
    collision_voxel: float = 0.004
    min_points: int = 50
    seed: int = 0
    params: MetricParams = field(default_factory=MetricParams)
    load: TaskLoad | None = None

    def __post_init__(self) -> None:
        if not (0.0 < self.threshold <= 1.0):
            raise InvalidInputError(f"threshold must be in (0, 1], got {self.threshold}", field="threshold")
        if not (np.isfinite(self.grid_pitch) and 0.001 <= self.grid_pitch <= 0.1):
            raise InvalidInputError(f"grid_pitch must be in [0.001, 0.1] m, got {self.grid_pitch}", field="grid_pitch")
        if not 0 <= self.rerank <= MAX_RERANK:
            raise InvalidInputError(f"rerank must be in [0, {MAX_RERANK}], got {self.rerank}", field="rerank")
        if self.max_poses < 1:
            raise InvalidInputError(f"max_poses must be >= 1, got {self.max_poses}", field="max_poses")
        if self.scorer not in ("network", "socp"):
            raise InvalidInputError(f"scorer must be 'network' or 'socp', got {self.scorer!r}", field="scorer")
        if self.heuristic not in ("cells", "random"):
            raise InvalidInputError(f"heuristic must be 'cells' or 'random', got {self.heuristic!r}", field="heuristic")
        if self.cloud_filter not in ("robust", "none"):
            raise InvalidInputError(
                f"cloud_filter must be 'robust' or 'none', got {self.cloud_filter!r}", field="cloud_filter"
            )
        if self.segment not in ("none", "auto"):
            raise InvalidInputError(f"segment must be 'none' or 'auto', got {self.segment!r}", field="segment")
        if self.object_hint is not None and (
            len(self.object_hint) != 3 or not np.all(np.isfinite(np.asarray(self.object_hint, dtype=np.float64)))
        ):
            raise InvalidInputError(
                f"object_hint must be 3 finite numbers, got {list(self.object_hint)}", field="object_hint"
            )


@dataclass(frozen=True)
class ContactFaces:
    """One candidate pair of contact faces and its object frame.

    Attributes:
        index: The pair's place among those that fit the gripper (0, or 0 and 1): what
            :attr:`GridCell.faces` and :attr:`GraspPose.faces` refer to. Which box axis is its
            normal is ``frame``'s y axis, not this index.
        frame: The box as {O} for this pair (``frame.transform()`` = ``T_request,O``).
        width: Distance between the faces (jaw separation), metres.
        grid_shape: Grid nodes ``(nx, nz)`` over the face.
    """

    index: int
    frame: OrientedBox
    width: float
    grid_shape: tuple[int, int]


@dataclass(frozen=True)
class GridCell:
    """One cell of a face grid (corners = contact pairs), in the request frame.

    Attributes:
        faces: Index into ``PlanResult.contact_faces``.
        ci: Cell index along the face's x.
        cj: Cell index along z.
        score: Mean of the 4 corners' normalised scores.
        occupied: Whether any cloud point projects into the cell.
        center: Cell centre midway between the faces, request frame, metres.
    """

    faces: int
    ci: int
    cj: int
    score: float
    occupied: bool
    center: Array


@dataclass(frozen=True)
class GridCells:
    """The cells of a plan's face grids as arrays, one row per cell (a :class:`GridCell` per row).

    Hundreds of cells come with every plan; arrays build and convert in a few operations where one
    object per cell costs a microsecond each. Iterating yields :class:`GridCell` rows.

    Attributes:
        faces: Index into ``PlanResult.contact_faces``, shape (M,).
        ci: Cell index along the face's x, shape (M,).
        cj: Cell index along z, shape (M,).
        score: Mean of the 4 corners' normalised scores, shape (M,).
        occupied: Whether any cloud point projects into the cell, shape (M,).
        center: Cell centres midway between the faces, request frame, metres, shape (M, 3).
    """

    faces: NDArray[np.int64]
    ci: NDArray[np.int64]
    cj: NDArray[np.int64]
    score: Array
    occupied: NDArray[np.bool_]
    center: Array

    @classmethod
    def of(cls, cells: Iterable[GridCell]) -> GridCells:
        """The arrays of some cells."""
        rows = list(cells)
        return cls(
            np.array([c.faces for c in rows], dtype=np.int64),
            np.array([c.ci for c in rows], dtype=np.int64),
            np.array([c.cj for c in rows], dtype=np.int64),
            np.array([c.score for c in rows], dtype=np.float64),
            np.array([c.occupied for c in rows], dtype=bool),
            np.array([c.center for c in rows], dtype=np.float64).reshape(-1, 3),
        )

    def __len__(self) -> int:
        return int(self.faces.shape[0])

    def __iter__(self) -> Iterator[GridCell]:
        rows = zip(self.faces.tolist(), self.ci.tolist(), self.cj.tolist(), self.score.tolist(), strict=True)
        for (faces, ci, cj, score), occupied, center in zip(rows, self.occupied.tolist(), self.center, strict=True):
            yield GridCell(faces, ci, cj, score, occupied, center)


@dataclass(frozen=True)
class GraspPose:
    """A ranked end-effector pose, in the request frame.

    Attributes:
        rank: 1 for the best.
        score: The cell score that ranks it.
        matrix: ``T_request,TCP``, shape (4, 4).
        pregrasp_matrix: The pre-grasp TCP pose (backed off along the approach), shape (4, 4).
        approach: Unit approach direction (TCP z), shape (3,).
        closing: Unit closing direction (TCP y), shape (3,).
        width: Opening before closing, metres.
        contacts: The two finger contacts ``c_1, c_2``, shape (2, 3), metres.
        approach_face: Face of {O} the hand comes through (``+x``, ``-x`` or ``+z``).
        faces: Index into ``PlanResult.contact_faces``.
        certificate: The SOCP result at these contacts when ``certify`` was asked.
        eta: The exact SOCP eta of its cell's measured contacts, N m, when the plan solved it
            (the exact re-rank, ``rerank``); ``None`` otherwise or where infeasible.
    """

    rank: int
    score: float
    matrix: Array
    pregrasp_matrix: Array
    approach: Array
    closing: Array
    width: float
    contacts: Array
    approach_face: str
    faces: int
    certificate: MetricResult | None = None
    eta: float | None = None


#: The hand checks of :class:`PoseChecks`, in the order a rejected candidate is counted at.
POSE_REJECTIONS = ("too_wide", "too_deep", "below_support", "collides")


@dataclass(frozen=True)
class PoseChecks:
    """What the poses step tried, and why the candidates it dropped were dropped.

    A candidate is a grasp centre with one of the three approach faces; a dropped one is counted
    at the first check it fails, in the order of :data:`POSE_REJECTIONS`, so
    ``candidates = too_wide + too_deep + below_support + collides + feasible``.

    Attributes:
        centres: Grasp centres tried: the occupied cells at or above the region's cut
            (``heuristic="cells"``), or the region points drawn (``"random"``).
        steep: Of them, those where the measured surface leans past the pads' friction cone
            (``atan(mu)``) against the jaws, or is a flank seen edge-on, too sparse to measure
            (``CellContacts.flank``): no approach is tried there.
        candidates: ``(centres - steep) x 3`` centre and approach pairs checked.
        too_wide: The opening the fingers need past the measured surface exceeds the hand's.
        too_deep: The fingers do not reach the grasp centre through that face.
        below_support: The hand would reach below the support plane (the box's bottom).
        collides: The hand's boxes meet points of the object or of the scene's other objects.
        feasible: Passed every check.
        returned: Poses answered, ``min(feasible, max_poses)``.
    """

    centres: int
    steep: int
    candidates: int
    too_wide: int
    too_deep: int
    below_support: int
    collides: int
    feasible: int
    returned: int

    def to_dict(self) -> dict[str, int]:
        """The counts by name (the wire's ``pose_checks``)."""
        return {name: int(getattr(self, name)) for name in self.__dataclass_fields__}


@dataclass(frozen=True)
class SegmentPlan:
    """How one segment of a sequence scores the plan's grid.

    Attributes:
        index: The segment's place in the sequence (0 first).
        object_pose: ``T_request,O`` at the segment's start (the object moved by the earlier
            segments), shape (4, 4).
        scorer: ``network`` or ``socp`` for this segment.
        scorer_reason: Why the exact SOCP scored it (outside the network's envelope), else ``None``.
        region_cells: Occupied cells in the segment's region.
        turn_angles: Where along its turn the segment was scored, radians from its start (``(0,)``:
            at its start alone; a turn that tilts gravity every 30 degrees and at its end).
    """

    index: int
    object_pose: Array
    scorer: str
    scorer_reason: str | None
    region_cells: int
    turn_angles: tuple[float, ...] = (0.0,)


@dataclass(frozen=True)
class SequenceGrasp:
    """One grasp of a sequence's plan, serving a run of consecutive segments.

    Attributes:
        first: The first segment it serves.
        last: The last segment it serves (inclusive).
        object_pose: ``T_request,O`` where the grasp is taken (the run's start), shape (4, 4).
        set_down_pose: ``T_request,O`` at the run's end, where the object is set down for the next
            grasp (``None`` for the last grasp), shape (4, 4).
        region_cells: Occupied cells in every region of the run.
        poses: Ranked poses, request frame, at ``object_pose``.
        pose_checks: What the poses step tried for them, and why it dropped the rest.
    """

    first: int
    last: int
    object_pose: Array
    set_down_pose: Array | None
    region_cells: int
    poses: tuple[GraspPose, ...]
    pose_checks: PoseChecks


@dataclass(frozen=True)
class SequencePlan:
    """The plan of a sequence of screws (issue #14).

    Attributes:
        segments: Each segment's scoring.
        grasps: The fewest grasps, each serving a run of consecutive segments, in order.
        single_grasp: One grasp serves every segment.
        regrasps: ``len(grasps) - 1``.
    """

    segments: tuple[SegmentPlan, ...]
    grasps: tuple[SequenceGrasp, ...]
    single_grasp: bool
    regrasps: int


@dataclass(frozen=True)
class PlanResult:
    """Everything the planner computed for one request (request frame unless said otherwise).

    Attributes:
        bounding_box: The cloud's box.
        object_frame: ``T_request,O`` of the best face pair, shape (4, 4).
        contact_faces: Every face pair that fits the gripper.
        grid: Every cell of every face pair (its score, whether the cloud occupies it, its centre).
        region_indices: Indices of the received cloud's points in the ideal grasping region.
        region_scores: Their scores.
        region_centroid: The mean of the region's points, shape (3,), metres.
        point_scores: Score of every received point (its best cell's), shape (N,); -inf for the
            points conditioning removed.
        cloud: What conditioning kept and removed, and the box estimator.
        poses: Ranked poses.
        pose_checks: What the poses step tried, and why it dropped the rest (an empty ``poses``
            says why here).
        gripper: The gripper used.
        scorer: ``network`` or ``socp``.
        scorer_reason: Why the plan was scored by the exact SOCP although the network was asked
            for (the request lay outside its training envelope), else ``None``.
        model: Model name (for the network scorer) or ``socp``.
        timing_ms: Stage name -> milliseconds.
        sequence: The sequence's plan when the request gave ``screws`` (the region and poses above
            are then its first grasp's), else ``None``.
    """

    bounding_box: OrientedBox
    object_frame: Array
    contact_faces: tuple[ContactFaces, ...]
    grid: GridCells
    region_indices: NDArray[np.int64]
    region_scores: Array
    region_centroid: Array
    point_scores: Array
    cloud: CloudReport
    poses: tuple[GraspPose, ...]
    pose_checks: PoseChecks
    gripper: Gripper
    scorer: str
    scorer_reason: str | None
    model: str
    timing_ms: dict[str, float]
    sequence: SequencePlan | None = None
