"""One chunk of training data = one cuboid: its screws, contact grid and SOCP labels.

A chunk is a pure function of ``(family, seed, index)``, so chunks can be made in any order, on
any worker, and re-made identically. Families (DESIGN.md section 5, choices in docs/data.md):

* ``v1`` (the paper's pivots): box sizes uniform in the Panda's reach, one screw along a bottom edge
  perpendicular to the contact faces (edge 0 or 1), the edge's ends on the table, a grid of about
  650 contact pairs, 50 friction draws.
* ``v2`` (ours, wide): wider box sizes and eight screws per cuboid from every family a user sends
  (two pivots about any bottom edge, horizontal, pour, vertical, long axis, two random lines), a
  grid of about 160 pairs per screw, 10 friction draws.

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

FAMILIES = ("v1", "v2")


@dataclass(frozen=True)
class FamilySpec:
    """How one data family draws its cuboids.

    Attributes:
        name: ``v1`` or ``v2``.
        cuboids: Default number of cuboids.
        draws: Friction draws per pair (mu ~ N(mu_mean, mu_std), clipped at mu_min).
        extents_low: Smallest box sizes (dx, dy, dz), metres.
        extents_high: Largest box sizes, metres (dy stays under the Panda's 0.08 m opening).
        pairs_per_screw: Target size of the contact grid.
        pitch_bounds: Smallest and largest grid pitch, metres.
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


FAMILY_SPECS = {
    "v1": FamilySpec("v1", 144, 50, (0.05, 0.03, 0.08), (0.25, 0.075, 0.30), 650, (0.003, 0.01)),
    "v2": FamilySpec("v2", 200, 10, (0.04, 0.02, 0.04), (0.30, 0.078, 0.32), 160, (0.004, 0.02)),
}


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
    extents = rng.uniform(fam.extents_low, fam.extents_high)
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
    pitch = float(np.clip(np.sqrt(extents[0] * extents[2] / fam.pairs_per_screw), *fam.pitch_bounds))
    grid = face_grid(extents, pitch)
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
        if float(eta_mean.max() - eta_mean.min()) <= EQUAL_RANGE:  # no ranking to learn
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
