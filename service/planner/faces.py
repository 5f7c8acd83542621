"""Planner steps 1-3: the conditioned cloud, its box, the candidate face pairs and their grids.

``prepare(points, screw, options) -> PlanSetup`` validates the cloud, conditions it
(:mod:`screwmetric.geometry.conditioning`), fits the box (gravity-aligned by default, extents by
the edge fit when ``cloud_filter="robust"``) and stands it on the support plane when one was
found; then, for each horizontal box axis whose face pair fits the gripper, builds {O}, the
antipodal grid and the cloud's projection on the faces. :func:`score_cells` is step 4 and the
cell scores of step 5.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from screwmetric.compiled import columns, compiled
from screwmetric.errors import InvalidInputError, ObjectTooWideError
from screwmetric.geometry.conditioning import CloudReport
from screwmetric.geometry.grid import FaceGrid, face_grid
from screwmetric.geometry.obb import OrientedBox, object_frame
from screwmetric.geometry.screw import Screw, transform_screw
from screwmetric.geometry.se3 import invert, transform_points
from screwmetric.socp.normalise import min_max
from screwmetric.socp.problem import MetricParams
from service.planner.clearance import SurfaceEnvelope
from service.planner.collision import OccupancyGrid
from service.planner.contacts import CellContacts, FaceCloud
from service.planner.object_cloud import StageClock, object_cloud
from service.planner.scoring import PairScorer, SocpScorer, envelope_violations
from service.planner.slopes import contacts_and_slopes
from service.planner.types import ContactFaces, PlanOptions

Array = NDArray[np.float64]

#: Other objects farther than this outside the object's box cannot touch the hand, metres.
SCENE_REACH = 0.35
#: The hand's collision and clearance checks use at most this many of the cloud's points.
HAND_CHECK_POINTS = 8000


@dataclass(frozen=True)
class FacePlan:
    """One candidate face pair, built whole: its frame, grid, task and the cloud projected on it.

    Attributes:
        faces: The pair, its frame {O} and grid shape.
        to_object: ``T_O,request``, shape (4, 4).
        screw: The task screw in {O}.
        env_points: Environment contacts in {O}, shape (E, 3), metres.
        env_normals: Their inward normals in {O}, shape (E, 3).
        grid: The antipodal grid of contact pairs.
        local: The kept cloud in {O}, shape (M, 3), metres.
        point_cells: Each point's cell ``(ci, cj)``, shape (M, 2).
        occupied: Whether any point projects into each cell, shape (nx - 1, nz - 1).
        scene_local: Points of the scene's other objects in {O}, shape (K, 3).
        cell_scores: The cells' scores in [0, 1], shape (nx - 1, nz - 1), once scored
            (:meth:`scored`; ``None`` before).
        cell_priority: The order the poses are tried in, per cell, when the exact re-rank set one
            (:meth:`reranked`, :func:`~service.planner.exact.rerank`); ``None``: the scores.
        cell_eta: The exact SOCP eta of the re-ranked cells, N m (NaN elsewhere), or ``None``.
        params: This pair's SOCP parameters where they are not the plan's (a later segment of a
            sequence: gravity in {O} turned by the earlier segments), else ``None``.
    """

    faces: ContactFaces
    to_object: Array
    screw: Screw
    env_points: Array
    env_normals: Array
    grid: FaceGrid
    local: Array
    point_cells: NDArray[np.int64]
    occupied: NDArray[np.bool_]
    scene_local: Array
    cell_scores: Array | None = None
    cell_priority: Array | None = None
    cell_eta: Array | None = None
    params: MetricParams | None = None
    _derived: dict[Any, Any] = field(default_factory=dict, compare=False, repr=False)

    def scored(self, cell_scores: Array) -> FacePlan:
        """This pair with its cells' scores (the derived hand-check structures carried over)."""
        return replace(self, cell_scores=cell_scores)

    def reranked(self, priority: Array, eta: Array) -> FacePlan:
        """This scored pair with the exact re-rank's priority and etas, shapes (nx - 1, nz - 1)."""
        return replace(self, cell_priority=priority, cell_eta=eta)

    def task_params(self, plan_params: MetricParams) -> MetricParams:
        """The SOCP parameters of this pair's task: its own (:attr:`params`), else the plan's."""
        return plan_params if self.params is None else self.params

    @property
    def priority(self) -> Array:
        """The order the poses are tried in, per cell: the re-rank's, else the scores."""
        return self.scores if self.cell_priority is None else self.cell_priority

    @property
    def scores(self) -> Array:
        """The cells' scores, shape (nx - 1, nz - 1).

        Raises:
            ValueError: the pair is not scored yet (a planner bug, not a request error).
        """
        if self.cell_scores is None:
            raise ValueError("the face pair is not scored yet: call scored() first")
        return self.cell_scores

    def face_cloud(self, noise: float | None) -> FaceCloud:
        """The cloud on this pair's grid, for the contacts (``noise``: the measured depth noise)."""
        return FaceCloud(
            self.local, self.point_cells, self.grid.xs, self.grid.zs, 0.5 * self.faces.frame.extents, noise
        )

    def measured(self, noise: float | None, cells: NDArray[np.int64]) -> tuple[CellContacts, Array]:
        """:func:`~service.planner.slopes.contacts_and_slopes` of ``cells`` (M, 2) on this pair's cloud.

        Kept for the same ``noise`` and cells: the exact re-rank and the poses both measure the
        region's cells (:func:`~service.planner.exact.rerank`, the poses' grasp centres), and one
        measurement (a pass over the pair's points) serves both.
        """
        key = ("measured", noise, cells.tobytes())
        if key not in self._derived:
            self._derived[key] = contacts_and_slopes(self.face_cloud(noise), cells)
        found: tuple[CellContacts, Array] = self._derived[key]
        return found

    def envelope(self) -> SurfaceEnvelope:
        """How far out the cloud reaches on each side over the face (built on first use)."""
        if "envelope" not in self._derived:
            self._derived["envelope"] = SurfaceEnvelope(self._sparse(), 0.5 * self.faces.frame.extents)
        envelope: SurfaceEnvelope = self._derived["envelope"]
        return envelope

    def _sparse(self) -> Array:
        """At most :data:`HAND_CHECK_POINTS` of the cloud in {O}, a fixed stride through it.

        The hand's checks look for matter in boxes a centimetre or more across (voxels of 4 mm,
        an envelope in bins of 4 mm): a cloud 2.5 mm apart says no more there than one 5 mm apart.
        """
        return self.local[:: max(1, -(-self.local.shape[0] // HAND_CHECK_POINTS))]

    def occupancy(self, voxel: float) -> OccupancyGrid:
        """The cloud's voxel occupancy in {O} (built on first use)."""
        key = ("occupancy", voxel)
        if key not in self._derived:
            half = 0.5 * self.faces.frame.extents
            self._derived[key] = OccupancyGrid(self._sparse(), -half, half, voxel)
        grid: OccupancyGrid = self._derived[key]
        return grid

    def scene_occupancy(self, voxel: float) -> OccupancyGrid | None:
        """Occupancy of the other objects of a scene crop in {O}, within the hand's reach (or ``None``)."""
        if self.scene_local.shape[0] == 0:
            return None
        key = ("scene", voxel)
        if key not in self._derived:
            reach = 0.5 * self.faces.frame.extents + SCENE_REACH
            near = np.all(np.abs(self.scene_local) <= reach, axis=1)
            self._derived[key] = OccupancyGrid(self.scene_local[near], -reach, reach, voxel)
        grid: OccupancyGrid = self._derived[key]
        return grid


def _candidate_faces(box: OrientedBox, up: Array, options: PlanOptions) -> list[OrientedBox]:
    """The frames {O} of the face pairs (about each horizontal box axis) that fit the gripper."""
    frames = [object_frame(box, up, axis) for axis in (0, 1)]
    widths = [float(f.extents[1]) for f in frames]
    fits = [f for f, w in zip(frames, widths, strict=True) if w + options.fit_margin <= options.gripper.max_opening]
    if not fits:
        raise ObjectTooWideError(
            f"the object is too wide for the gripper: its narrowest horizontal side is {min(widths):.3f} m, and "
            f"{options.gripper.name} opens {options.gripper.max_opening:.3f} m (with a {options.fit_margin:.3f} m "
            "margin); grasp a narrower object or use a wider gripper",
            field="points",
        )
    return fits


def env_in_object(options: PlanOptions, to_object: Array) -> tuple[Array, Array]:
    """``options.env_contacts`` in the frame of ``to_object`` (``T_O,request``): points (E, 3), unit normals (E, 3)."""
    if not options.env_contacts:
        return np.zeros((0, 3)), np.zeros((0, 3))
    points = np.array([e.point for e in options.env_contacts], dtype=np.float64)
    normals = np.array([e.normal for e in options.env_contacts], dtype=np.float64)
    if not (np.all(np.isfinite(points)) and np.all(np.isfinite(normals))):
        raise InvalidInputError("environment contacts must be finite", field="env_contacts")
    norms = np.linalg.norm(normals, axis=1)
    if np.any(np.abs(norms - 1.0) > 1e-3):
        raise InvalidInputError("environment contact normals must be unit vectors", field="env_contacts")
    return transform_points(to_object, points), (normals / norms[:, None]) @ to_object[:3, :3].T


def _project(grid: FaceGrid, to_object: Array, points: Array) -> tuple[Array, NDArray[np.int64], NDArray[np.bool_]]:
    """The cloud projected on a pair's faces: ``(local, point_cells, occupied)`` (see :class:`FacePlan`)."""
    local = transform_points(to_object, points)
    xs, zs = grid.xs, grid.zs
    x, z = columns(local, 0, 2)
    cells, occupied = _cells_of(
        x,
        z,
        float(xs[0]),
        float(xs[1] - xs[0]),
        xs.shape[0] - 1,
        float(zs[0]),
        float(zs[1] - zs[0]),
        zs.shape[0] - 1,
    )
    return local, cells.T, occupied  # point cells (N, 2), by column


@compiled
def _cells_of(
    x: Array, z: Array, x0: float, dx: float, nx: int, z0: float, dz: float, nz: int
) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:  # pragma: no cover - compiled
    """Each point's grid cell, shape (2, N), and which cells hold a point, shape (nx, nz).

    The cell is ``(floor((x - x0) / dx), floor((z - z0) / dz))``, clipped into ``nx x nz``.
    """
    cells = np.empty((2, x.shape[0]), np.int64)
    occupied = np.zeros((nx, nz), np.bool_)
    for k in range(x.shape[0]):
        i = min(max(int(np.floor((x[k] - x0) / dx)), 0), nx - 1)
        j = min(max(int(np.floor((z[k] - z0) / dz)), 0), nz - 1)
        cells[0, k], cells[1, k] = i, j
        occupied[i, j] = True
    return cells, occupied


@dataclass(frozen=True)
class PlanSetup:
    """The score-independent part of a plan.

    The conditioned cloud, its box, and the candidate face pairs with their grids, the screw and
    the environment in each {O}, and the cloud projected on each pair's faces.

    Attributes:
        points: The kept points, shape (M, 3), request frame.
        indices: Their rows in the received cloud, shape (M,).
        received: Points in the request.
        box: The box of the kept points.
        faces: The candidate face pairs.
        cloud: What conditioning kept and removed, and the box estimator.
        timing_ms: ``validate``, ``condition`` (segmentation and the outlier filter), ``box`` (the
            fit) and ``faces`` (grids and projections), milliseconds.
    """

    points: Array
    indices: NDArray[np.int64]
    received: int
    box: OrientedBox
    faces: tuple[FacePlan, ...]
    cloud: CloudReport
    timing_ms: dict[str, float]


def prepare(
    points: NDArray[np.floating[Any]], screw: Screw, opts: PlanOptions, *, deadline: float | None = None
) -> PlanSetup:
    """Steps 1-3 and the projection of step 5 (see the module docstring); stops past ``deadline``."""
    clock = StageClock(deadline)
    obj = object_cloud(points, opts, clock.lap)
    box, kept, up = obj.box, obj.points, obj.up
    face_plans: list[FacePlan] = []
    for k, frame in enumerate(_candidate_faces(box, up, opts)):
        to_object = invert(frame.transform())
        env_p, env_n = env_in_object(opts, to_object)
        grid = face_grid(frame.extents, opts.grid_pitch)
        faces = ContactFaces(k, frame, float(frame.extents[1]), grid.shape)
        local, point_cells, occupied = _project(grid, to_object, kept)
        face_plans.append(
            FacePlan(
                faces,
                to_object,
                transform_screw(to_object, screw),
                env_p,
                env_n,
                grid,
                local,
                point_cells,
                occupied,
                transform_points(to_object, obj.scene),
                params=None if opts.load is None else opts.load.in_object(to_object, frame.center, opts.params),
            )
        )
    clock.lap("faces")
    return PlanSetup(kept, obj.indices, obj.received, box, tuple(face_plans), obj.cloud, clock.timing)


def scorer_for(setup: PlanSetup, scorer: PairScorer, params: MetricParams) -> tuple[PairScorer, str | None]:
    """The scorer a plan uses, and why when it is not the one asked for.

    A network scorer whose training envelope the plan's SOCP parameters (friction outside the
    draws, or a mass, centre of mass, gravity, force limit or torsion radius the data never had:
    :meth:`~models.envelope.TrainingEnvelope.parameter_violations`), a face pair's box, its screw
    or its environment contacts fall outside (:func:`~service.planner.scoring.envelope_violations`) gives way to the
    exact SOCP for the whole plan (the pairs' scores are normalised together, so one scale for
    all); the reason names what lay outside. Any other scorer is kept, with no reason.
    """
    envelope = getattr(scorer, "envelope", None)
    if envelope is None:
        return scorer, None
    by_parameter: dict[str, str] = {}  # one reason per parameter: its value in the first pair's {O}
    reasons: list[str] = []
    for fp in setup.faces:
        for reason in envelope.parameter_violations(vars(fp.task_params(params))):
            by_parameter.setdefault(reason.split(" ", 1)[0], reason)
        reasons += envelope_violations(envelope, fp.faces.frame.extents, fp.screw, fp.env_points)
    reasons = [*by_parameter.values(), *reasons]
    if not reasons:
        return scorer, None
    listed = "; ".join(dict.fromkeys(reasons))
    return SocpScorer(params), f"outside network {scorer.name}'s training envelope ({listed}): scored by the exact SOCP"


def score_cells(setup: PlanSetup, scorer: PairScorer) -> list[Array]:
    """Step 4 and the cell scores of step 5: per face pair, shape (nx - 1, nz - 1), in [0, 1]."""
    raws = [
        (scorer if fp.params is None or not isinstance(scorer, SocpScorer) else SocpScorer(fp.params))(
            fp.grid.contacts, fp.grid.normals, fp.screw, fp.env_points, fp.env_normals
        )
        for fp in setup.faces
    ]
    normalised = min_max(np.concatenate(raws))
    cells, offset = [], 0
    for fp, raw in zip(setup.faces, raws, strict=True):
        nx, nz = fp.grid.shape
        nodes = normalised[offset : offset + nx * nz].reshape(nx, nz)
        offset += raw.shape[0]
        cells.append(0.25 * (nodes[:-1, :-1] + nodes[1:, :-1] + nodes[:-1, 1:] + nodes[1:, 1:]))
    return cells
