"""FGE of one trial: how close the network's top cells come to the SOCP optimum (DESIGN.md section 6).

For one cloud, screw and environment: the pipeline's grid is scored twice, by the network (I_a)
and by the SOCP (I_c). The top ``k`` occupied cells of I_a and the top ``m`` of I_c are solved
with the SOCP at their contact pairs on the measured surface (:mod:`service.planner.contacts`;
nominal parameters); the ``m + k`` etas are min-max normalised (an infeasible pair takes the worst
feasible eta; a range within the solver's tolerance is a tie, every pair at 1) and **FGE** is the
best normalised value among the ``k``. **FGE@1** is the eta of the network's single top cell,
min-max normalised over *all* occupied cells. The same two scores are given for a random ranking
(averaged over many seeded draws) and for the task-agnostic grasp nearest the box centre. A trial
whose occupied pairs are all infeasible has no FGE (``None``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.screw import Screw
from screwmetric.socp.normalise import ETA_DIGITS, ETA_TIE, fill_infeasible, min_max
from service.planner.exact import cell_etas, scored_plans
from service.planner.faces import prepare, score_cells
from service.planner.pipeline import network_scorer
from service.planner.scoring import PairScorer, SocpScorer
from service.planner.types import PlanOptions

Array = NDArray[np.float64]


@dataclass(frozen=True)
class BaselineScores:
    """FGE and FGE@1 of a baseline ranking."""

    fge: float | None
    fge_at_1: float | None


@dataclass(frozen=True)
class FgeResult:
    """FGE of one trial.

    Attributes:
        fge: Best normalised eta among the network's top k (None when every pair is infeasible).
        fge_at_1: Normalised eta of the network's top cell over all occupied cells.
        k: Network cells compared.
        m: SOCP cells compared.
        occupied_cells: Occupied cells on all candidate face pairs.
        infeasible_cells: How many of them the SOCP finds infeasible.
        eta_best_network: SOCP eta of the network's top cell, N m (None when infeasible).
        eta_best_socp: Best SOCP eta over the occupied cells, N m.
        baselines: ``random`` (mean over draws) and ``centre`` (nearest the box centre).
        scorer: What ranked the cells: ``network``, or ``socp`` where the trial lay outside the
            network's training envelope (:func:`~service.planner.faces.scorer_for`).
        box_extents: The plan's box sides (long horizontal, short horizontal, up), metres, or
            ``None`` (scores computed from arrays alone).
    """

    fge: float | None
    fge_at_1: float | None
    k: int
    m: int
    occupied_cells: int
    infeasible_cells: int
    eta_best_network: float | None
    eta_best_socp: float | None
    baselines: dict[str, BaselineScores]
    scorer: str = "network"
    box_extents: tuple[float, float, float] | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON form of ``screwgrasp fge eval --json``."""
        out = asdict(self)
        out["baselines"] = {name: asdict(b) for name, b in self.baselines.items()}
        return out


def fge_trial(
    points: NDArray[np.floating[Any]],
    screw: Screw,
    options: PlanOptions | None = None,
    *,
    k: int = 10,
    m: int = 100,
    network: PairScorer | None = None,
    random_draws: int = 1000,
    seed: int = 0,
) -> FgeResult:
    """FGE, FGE@1 and both baselines for one trial.

    Args:
        points: Cloud in the request frame, shape (N, 3), metres.
        screw: Task screw in the request frame.
        options: Planner options (grid, box, environment contacts, SOCP parameters).
        k: Network cells (10 for simulated clouds, 5 for real ones).
        m: SOCP cells, ``m > k`` (100 simulated, 50 real).
        network: The network scorer (the shipped default when ``None``).
        random_draws: Draws averaged for the random baseline.
        seed: Seed of the random baseline.

    Returns:
        The scores.

    Raises:
        InvalidInputError: ``k < 1`` or ``m <= k``; and whatever the planner raises for bad input.
    """
    if k < 1 or m <= k:
        raise InvalidInputError(f"need 1 <= k < m, got k={k}, m={m}", field="k")
    opts = options or PlanOptions()
    setup = prepare(points, screw, opts)
    # Ranking I_a is the plan's own: the scorer it uses (the exact SOCP outside the network's
    # training envelope) and the order its poses are tried in (the exact re-rank's priority).
    plans, _, reason = scored_plans(setup, network or network_scorer(), opts)
    socp_cells = score_cells(setup, SocpScorer(opts.params))

    net_s, socp_s, etas, feasible, dist = [], [], [], [], []
    for fp, socp in zip(plans, socp_cells, strict=True):
        cells = np.argwhere(fp.occupied)
        eta, ok, contacts = cell_etas(fp, cells, setup.cloud.noise, opts.params)
        net_s.append(fp.priority[cells[:, 0], cells[:, 1]])
        socp_s.append(socp[cells[:, 0], cells[:, 1]])
        etas.append(eta)
        feasible.append(ok)
        dist.append(np.hypot(contacts[:, 0, 0], contacts[:, 0, 2]))
    scores = fge_scores(
        np.concatenate(etas),
        np.concatenate(feasible),
        np.concatenate(net_s),
        np.concatenate(socp_s),
        np.concatenate(dist),
        k=k,
        m=m,
        random_draws=random_draws,
        seed=seed,
    )
    ext = setup.box.extents
    return replace(
        scores,
        scorer="network" if reason is None else "socp",
        box_extents=(float(ext[0]), float(ext[1]), float(ext[2])),
    )


def fge_scores(
    eta: Array,
    feasible: NDArray[np.bool_],
    network_score: Array,
    socp_score: Array,
    centre_distance: Array,
    *,
    k: int,
    m: int,
    random_draws: int = 1000,
    seed: int = 0,
) -> FgeResult:
    """FGE, FGE@1 and both baselines from the occupied cells' SOCP etas and rankings.

    Args:
        eta: SOCP eta of each occupied cell's contact pair, shape (N,), N m (any value where
            infeasible).
        feasible: Whether that SOCP is feasible, shape (N,).
        network_score: The plan's cell ranking I_a (the network's score, or the exact re-rank's
            priority where it ran), shape (N,).
        socp_score: The SOCP's cell score (ranking I_c), shape (N,).
        centre_distance: Distance of the cell's contact from the face centre, shape (N,), metres.
        k: Network cells compared.
        m: SOCP cells compared.
        random_draws: Draws averaged for the random baseline.
        seed: Seed of the random baseline.

    Returns:
        The scores. Etas are compared to ``ETA_TOLERANCE``: a range of compared etas within it is a
        tie, so every pair compared scores 1 (FGE = 1), not solver noise stretched over [0, 1].
    """
    # Rankings and ranges see values to solver tolerance only: the solver's answers reproduce to
    # about 1e-12 between histories, the network's to float32 noise between thread counts, and
    # a near-tie broken by that noise must not change a trial's FGE between two processes.
    net_a, socp_a = np.round(network_score, 6), np.round(socp_score, 8)
    eta = np.round(eta, ETA_DIGITS)
    ok = np.asarray(feasible, dtype=bool)
    n = eta.shape[0]
    baselines_none = {"random": BaselineScores(None, None), "centre": BaselineScores(None, None)}
    if not ok.any():
        return FgeResult(None, None, k, m, n, n, None, None, baselines_none)

    filled = fill_infeasible(eta, ok)
    all_norm = min_max(filled, ETA_TIE)
    top_m = np.argsort(-socp_a, kind="stable")[:m]

    def fge_of(top_k: NDArray[np.int64]) -> float:
        values = min_max(filled[np.concatenate([top_k, top_m])], ETA_TIE)
        return float(values[: top_k.shape[0]].max())

    order_net = np.argsort(-net_a, kind="stable")
    order_centre = np.argsort(centre_distance, kind="stable")
    rng = np.random.default_rng(seed)
    draws = [rng.permutation(n) for _ in range(random_draws)]
    random_scores = BaselineScores(
        float(np.mean([fge_of(d[:k]) for d in draws])), float(np.mean([all_norm[d[0]] for d in draws]))
    )
    best = int(order_net[0])
    return FgeResult(
        fge=fge_of(order_net[:k]),
        fge_at_1=float(all_norm[best]),
        k=k,
        m=m,
        occupied_cells=n,
        infeasible_cells=int((~ok).sum()),
        eta_best_network=float(eta[best]) if ok[best] else None,
        eta_best_socp=float(eta[ok].max()),
        baselines={
            "random": random_scores,
            "centre": BaselineScores(fge_of(order_centre[:k]), float(all_norm[order_centre[0]])),
        },
    )
