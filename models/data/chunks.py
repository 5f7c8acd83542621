"""One chunk of training data = one cuboid: its screws, contact grid and SOCP labels.

A chunk is a pure function of ``(family, seed, index)``, so chunks can be made in any order, on
any worker, and re-made identically. Families (DESIGN.md section 5, choices in docs/data.md):

* ``v1`` (the paper's pivots): box sizes uniform in the Panda's reach, one screw along a bottom edge
  perpendicular to the contact faces (edge 0 or 1), the edge's ends on the table, a grid of about
  650 contact pairs, 50 friction draws.
* ``v2`` (ours, wide): wider box sizes and eight screws per cuboid from every family a user sends
  (two pivots about any bottom edge, horizontal, pour, vertical, long axis, two random lines), a
  grid of about 160 pairs per screw, 10 friction draws.
* ``v3`` (every box the Panda can grasp, issue #12): the jaw side 5-78 mm and the other sides
  10-350 mm, weighted toward the boxes v2 never saw (:func:`v3_extents`: half the cuboids have a
  thin jaw side of 5-20 mm, half have one short side of 10-40 mm, the rest drawn log-uniformly),
  the eight v2 screws, a grid of about 160 pairs per screw with a pitch down to 1 mm and at
  least four intervals across the shorter face side, 10 friction draws.

Labels: for every pair and draw the SOCP eta (fast path, draws share the cuboid's friction
values); an infeasible draw takes the worst feasible eta of its group (the FGE convention of
DESIGN.md section 6); the pair's eta is the mean over draws; labels are min-max normalised per
group (one cuboid and one screw). A group with no feasible pair, or with all pairs equal, carries
no ranking and is left out (counted in the chunk's stats).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from models.data.screws import V2_SCREW_FAMILIES, TaskScrew, pivot_screw, sample_screw
from models.features import FEATURE_NAMES, pair_features
from screwmetric.errors import InvalidInputError
from screwmetric.geometry.grid import face_grid
from screwmetric.socp.fast import solve_batch
from screwmetric.socp.normalise import EQUAL_RANGE, fill_infeasible, min_max
from screwmetric.socp.problem import MetricParams

FAMILIES = ("v1", "v2", "v3")


@dataclass(frozen=True)
class FamilySpec:
    """How one data family draws its cuboids.

    Attributes:
        name: ``v1``, ``v2`` or ``v3``.
        cuboids: Default number of cuboids.
        draws: Friction draws per pair (mu ~ N(mu_mean, mu_std), clipped at mu_min).
        extents_low: Smallest box sizes (dx, dy, dz), metres.
        extents_high: Largest box sizes, metres (dy stays under the Panda's 0.08 m opening).
        pairs_per_screw: Target size of the contact grid.
        pitch_bounds: Smallest and largest grid pitch, metres.
        min_intervals: Grid intervals the shorter face side gets at least (the pitch shrinks to
            fit, down to ``pitch_bounds[0]``); 0 leaves the pitch to ``pairs_per_screw``.
        equal_range: A group whose mean etas span this or less (N m) ranks nothing and is left
            out. v1 and v2 keep float noise (``EQUAL_RANGE``, so they stay the data the shipped
            weights saw); v3 uses :data:`SOLVER_TIE`, since on its small boxes some groups span
            less than the solver's tolerance and their labels would be solver noise.
        mu_mean: Mean friction of the draws.
        mu_std: Standard deviation of the draws.
        mu_min: Lower clip of the draws.
    """

    name: str
    cuboids: int
    draws: int
    extents_low: tuple[float, float, float]
    extents_high: tuple[float, float, float]
    pairs_per_screw: int
    pitch_bounds: tuple[float, float]
    mu_mean: float = 0.3
    mu_std: float = 0.05
    mu_min: float = 0.05
    min_intervals: int = 0
    equal_range: float = EQUAL_RANGE


#: Mean etas closer than this are one value to the solver (N m): Clarabel's tolerance of 1e-8
#: (docs/socp.md) and half a step of margin.
SOLVER_TIE = 1.5e-8

FAMILY_SPECS = {
    "v1": FamilySpec("v1", 144, 50, (0.05, 0.03, 0.08), (0.25, 0.075, 0.30), 650, (0.003, 0.01)),
    "v2": FamilySpec("v2", 200, 10, (0.04, 0.02, 0.04), (0.30, 0.078, 0.32), 160, (0.004, 0.02)),
    "v3": FamilySpec(
        "v3",
        300,
        10,
        (0.01, 0.005, 0.01),
        (0.35, 0.078, 0.35),
        160,
        (0.001, 0.02),
        min_intervals=4,
        equal_range=SOLVER_TIE,
    ),
}

#: v3's thin jaw side (y) and short side (x or z), metres: what v2 never saw (issue #12).
V3_THIN_JAW = (0.005, 0.020)
V3_SHORT_SIDE = (0.010, 0.040)
#: Probability that a v3 cuboid gets a thin jaw side, and (independently) one short side.
V3_THIN_JAW_P = 0.5
V3_SHORT_SIDE_P = 0.5


def _log_uniform(rng: np.random.Generator, low: float, high: float) -> float:
    return float(np.exp(rng.uniform(np.log(low), np.log(high))))


def v3_extents(rng: np.random.Generator) -> NDArray[np.float64]:
    """A v3 cuboid's sides ``(dx, dy, dz)``, weighted toward what v2 ranks badly (issue #12).

    The jaw side ``dy`` is thin (uniform in :data:`V3_THIN_JAW`) with probability
    :data:`V3_THIN_JAW_P`, else uniform over the rest of the family's range (20-78 mm). ``dx``
    and ``dz`` are log-uniform over 10-350 mm (as many boxes of 10-20 mm as of 175-350 mm); with
    probability :data:`V3_SHORT_SIDE_P` one of them, chosen at random, is short instead (uniform
    in :data:`V3_SHORT_SIDE`).
    """
    fam = FAMILY_SPECS["v3"]
    lo, hi = fam.extents_low, fam.extents_high
    thin = rng.random() < V3_THIN_JAW_P
    dy = rng.uniform(*V3_THIN_JAW) if thin else rng.uniform(V3_THIN_JAW[1], hi[1])
    dx, dz = _log_uniform(rng, lo[0], hi[0]), _log_uniform(rng, lo[2], hi[2])
    if rng.random() < V3_SHORT_SIDE_P:
        short = rng.uniform(*V3_SHORT_SIDE)
        if rng.random() < 0.5:
            dx = short
        else:
            dz = short
    return np.array([dx, dy, dz])


def grid_pitch(fam: FamilySpec, extents: NDArray[np.float64]) -> float:
    """The contact grid's pitch on a cuboid of ``fam``: about ``pairs_per_screw`` pairs.

    ``sqrt(dx dz / pairs_per_screw)`` clipped to ``pitch_bounds``; with ``min_intervals`` the
    pitch also shrinks so the shorter face side gets that many intervals (a 10 mm side at the
    4 mm of an equal-area pitch would get only 3 nodes), never below ``pitch_bounds[0]``.
    """
    pitch = float(np.clip(np.sqrt(extents[0] * extents[2] / fam.pairs_per_screw), *fam.pitch_bounds))
    if fam.min_intervals:
        pitch = max(min(pitch, float(min(extents[0], extents[2])) / fam.min_intervals), fam.pitch_bounds[0])
    return pitch


def family_screw_families(family: str) -> tuple[str, ...]:
    """The screw families a data family draws for each cuboid, in order (``pivot`` alone for v1).

    Raises:
        InvalidInputError: unknown family.
    """
    family_spec(family)
    return ("pivot",) if family == "v1" else V2_SCREW_FAMILIES


def family_spec(family: str) -> FamilySpec:
    """The :class:`FamilySpec` of ``family``.

    Raises:
        InvalidInputError: unknown family.
    """
    try:
        return FAMILY_SPECS[family]
    except KeyError as exc:
        raise InvalidInputError(f"unknown data family {family!r}; use one of {FAMILIES}", field="family") from exc


@dataclass(frozen=True)
class ChunkSpec:
    """What to generate: cuboid ``index`` of ``family`` with ``seed`` and ``draws`` friction draws."""

    family: str
    index: int
    seed: int
    draws: int


def cuboid_screws(spec: ChunkSpec) -> tuple[NDArray[np.float64], list[TaskScrew], np.random.Generator]:
    """The cuboid's extents (dx, dy, dz), its task screws and the chunk's generator (for friction)."""
    fam = family_spec(spec.family)
    rng = np.random.default_rng([spec.seed, spec.index, FAMILIES.index(spec.family)])
    extents = v3_extents(rng) if spec.family == "v3" else rng.uniform(fam.extents_low, fam.extents_high)
    if spec.family == "v1":
        screws = [pivot_screw(extents, int(rng.integers(0, 2)))]
    else:
        screws = [sample_screw(rng, extents, f) for f in V2_SCREW_FAMILIES]
    return extents, screws, rng


def generate_chunk(spec: ChunkSpec) -> dict[str, Any]:
    """Make and label one cuboid's data.

    Args:
        spec: Family, index, seed and number of friction draws.

    Returns:
        ``{"columns": {name: array}, "stats": {"solves", "infeasible", "groups", "dropped_groups"}}``;
        columns are ``family, cuboid, group, screw_family, dx, dy, dz``, the 12 features of
        :data:`~models.features.FEATURE_NAMES`, ``eta_mean`` (N m), ``feasible_fraction`` and
        ``label`` in [0, 1].
    """
    fam = family_spec(spec.family)
    extents, screws, rng = cuboid_screws(spec)
    mus = np.maximum(rng.normal(fam.mu_mean, fam.mu_std, spec.draws), fam.mu_min)
    grid = face_grid(extents, grid_pitch(fam, extents))
    n_pairs = grid.contacts.shape[0]
    params = MetricParams()

    parts: dict[str, list[Any]] = {k: [] for k in ("group", "screw_family", "features", "eta", "feasible", "label")}
    solves = infeasible = dropped = 0
    for s_idx, task in enumerate(screws):
        etas = np.empty((spec.draws, n_pairs))
        ok = np.empty((spec.draws, n_pairs), dtype=bool)
        for d, mu in enumerate(mus):
            res = solve_batch(
                grid.contacts,
                grid.normals,
                task.screw.l,
                task.env_points,
                task.env_normals,
                params,
                mu=np.full(n_pairs, mu),
            )
            etas[d], ok[d] = res.eta, res.feasible
        solves += etas.size
        infeasible += int((~ok).sum())
        if not ok.any():
            dropped += 1
            continue
        eta_mean = fill_infeasible(etas, ok).mean(axis=0)
        if float(eta_mean.max() - eta_mean.min()) <= fam.equal_range:  # no ranking to learn
            dropped += 1
            continue
        parts["group"].append(np.full(n_pairs, spec.index * 16 + s_idx, dtype=np.int64))
        parts["screw_family"].append(np.full(n_pairs, task.family, dtype=object))
        parts["features"].append(pair_features(grid.contacts, task.screw).astype(np.float64))
        parts["eta"].append(eta_mean)
        parts["feasible"].append(ok.mean(axis=0))
        parts["label"].append(min_max(eta_mean))

    n_rows = sum(len(g) for g in parts["group"])
    features = np.concatenate(parts["features"]) if n_rows else np.zeros((0, 12))
    columns: dict[str, Any] = {
        "family": np.full(n_rows, spec.family, dtype=object),
        "cuboid": np.full(n_rows, spec.index, dtype=np.int64),
        "group": np.concatenate(parts["group"]) if n_rows else np.zeros(0, np.int64),
        "screw_family": np.concatenate(parts["screw_family"]) if n_rows else np.zeros(0, object),
        "dx": np.full(n_rows, extents[0]),
        "dy": np.full(n_rows, extents[1]),
        "dz": np.full(n_rows, extents[2]),
    }
    for k, name in enumerate(FEATURE_NAMES):
        columns[name] = features[:, k]
    columns["eta_mean"] = np.concatenate(parts["eta"]) if n_rows else np.zeros(0)
    columns["feasible_fraction"] = np.concatenate(parts["feasible"]) if n_rows else np.zeros(0)
    columns["label"] = np.concatenate(parts["label"]) if n_rows else np.zeros(0)
    stats = {"solves": solves, "infeasible": infeasible, "groups": len(screws), "dropped_groups": dropped}
    return {"columns": columns, "stats": stats}
