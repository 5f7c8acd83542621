"""The exact SOCP where the network is not enough: on cells' measured contacts, and the re-rank.

* :func:`cell_etas`: the SOCP eta of cells' finger contacts on the measured surface
  (:func:`~service.planner.contacts.cell_contacts`, pads parallel: inward normals ``+-y`` of
  {O}), one batched solve per face pair. FGE scores a plan against these (issue #12's exact
  re-rank and :func:`~service.planner.fge.fge_trial` both call it).
* :func:`exact_plans`: every occupied cell solved at its measured contacts, the cells' scores
  their normalised etas: how a plan is scored outside the network's training envelope (the
  measured surface, not the box's faces, is what the fingers touch; on a can or a bottle the two
  rank differently).
* :func:`scored_plans`: the one way a plan and its FGE score the face pairs (the network and
  the re-rank, or the exact SOCP outside the envelope).
* :func:`rerank`: the network's ``k`` best occupied cells over every face pair, solved exactly
  and put first in the order of their eta (issue #12): a network good to a Spearman of 0.95
  still swaps near-equal cells, and the exact metric on a handful of them costs a few
  milliseconds (docs/planner.md measures the curve). The cells' scores, and so the region, stay
  the network's; what changes is the order the poses are tried in (``priority``), and the poses
  of those cells carry their exact eta.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from screwmetric.socp.fast import solve_batch
from screwmetric.socp.normalise import ETA_DIGITS, ETA_TIE, fill_infeasible, min_max
from screwmetric.socp.problem import MetricParams
from service.planner.contacts import cell_contacts
from service.planner.faces import FacePlan, PlanSetup, score_cells, scorer_for
from service.planner.scoring import PairScorer
from service.planner.types import PlanOptions

Array = NDArray[np.float64]

#: Priority of a re-ranked cell the SOCP finds infeasible: after every other cell.
INFEASIBLE_PRIORITY = -1.0
#: Re-ranked feasible cells get ``RERANKED_PRIORITY + normalised eta``: before every other cell
#: (network scores lie in [0, 1]).
RERANKED_PRIORITY = 2.0


def cell_etas(
    fp: FacePlan,
    cells: NDArray[np.int64],
    noise: float | None,
    params: MetricParams,
    contacts: Array | None = None,
) -> tuple[Array, NDArray[np.bool_], Array]:
    """The SOCP at ``cells``' measured finger contacts.

    Args:
        fp: The face pair.
        cells: ``(ci, cj)``, shape (M, 2).
        noise: The depth noise the box fit measured, metres (widens the contacts' layer), or ``None``.
        params: The plan's SOCP parameters (the pair's own where it has them: :meth:`FacePlan.task_params`).
        contacts: The cells' contacts as this function returned them for the same pair's grid and
            cloud (another sample of a turn), shape (M, 2, 3) in {O}; ``None`` measures them.

    Returns:
        ``(eta, feasible, contacts)``: shapes (M,) in N m (meaningless where infeasible), (M,)
        and (M, 2, 3) in {O}.
    """
    if contacts is None:
        contacts = cell_contacts(fp.face_cloud(noise), cells).contacts
    if cells.shape[0] == 0:
        return np.zeros(0), np.zeros(0, dtype=bool), contacts
    normals = np.broadcast_to(fp.grid.normals[:1], contacts.shape)
    result = solve_batch(contacts, normals, fp.screw.l, fp.env_points, fp.env_normals, fp.task_params(params))
    return np.asarray(result.eta, dtype=np.float64), np.asarray(result.feasible, dtype=bool), contacts


def rerank(
    face_plans: list[FacePlan], k: int, noise: float | None, params: MetricParams, threshold: float = 0.0
) -> list[FacePlan]:
    """The face pairs with the network's ``k`` best occupied cells of the region re-ranked by the SOCP.

    Only cells of the region (scores at least ``threshold`` x the best occupied cell's) can give
    a pose, so only they are solved: the ``k`` with the highest scores over every pair (ties: the
    pair and cell order) get
    ``priority = RERANKED_PRIORITY + eta'``, ``eta'`` their etas rounded to solver tolerance and
    min-max normalised among the feasible ones (all 1 when they tie; the poses' order then falls
    back on the scores), or :data:`INFEASIBLE_PRIORITY` when infeasible; every other cell keeps
    its score as priority.
    ``cell_eta`` holds the etas (NaN elsewhere and where infeasible).

    Args:
        face_plans: Scored face pairs.
        k: Cells to solve; 0 returns ``face_plans`` unchanged.
        threshold: The plan's region threshold (relative to the best occupied cell's score).
        noise: The measured depth noise, metres, or ``None``.
        params: SOCP parameters.
    """
    if k <= 0:
        return face_plans
    found = [(fp.scores[fp.occupied], np.argwhere(fp.occupied)) for fp in face_plans]
    scores = np.concatenate([s for s, _ in found])
    region = np.flatnonzero(scores >= threshold * scores.max()) if scores.size else np.zeros(0, dtype=np.int64)
    owner = np.concatenate([np.full(len(s), i) for i, (s, _) in enumerate(found)])
    cells = np.concatenate([c for _, c in found])
    top = region[np.argsort(-scores[region], kind="stable")[:k]]
    etas, feasible = np.full(top.shape[0], np.nan), np.zeros(top.shape[0], dtype=bool)
    per_pair = [np.flatnonzero(owner[top] == i) for i in range(len(face_plans))]  # each pair's share of top
    for i, (fp, mine) in enumerate(zip(face_plans, per_pair, strict=True)):
        if mine.size:
            # the pair's region cells measured once, as its poses measure them (FacePlan.measured)
            in_region = region[owner[region] == i]  # ascending: the pair's argwhere order
            measured, _ = fp.measured(noise, cells[in_region])
            contacts = measured.contacts[np.searchsorted(in_region, top[mine])]
            etas[mine], feasible[mine], _ = cell_etas(fp, cells[top[mine]], noise, params, contacts)
    norm = np.full(top.shape[0], INFEASIBLE_PRIORITY)
    if feasible.any():
        norm[feasible] = RERANKED_PRIORITY + min_max(np.round(etas[feasible], ETA_DIGITS), ETA_TIE)
    out = []
    for fp, mine in zip(face_plans, per_pair, strict=True):
        priority, cell_eta = fp.scores.copy(), np.full(fp.scores.shape, np.nan)
        ci, cj = cells[top[mine]].T
        priority[ci, cj] = norm[mine]
        cell_eta[ci, cj] = np.where(feasible[mine], etas[mine], np.nan)
        out.append(fp.reranked(priority, cell_eta))
    return out


def exact_plans(
    face_plans: tuple[FacePlan, ...],
    noise: float | None,
    params: MetricParams,
    along: tuple[tuple[FacePlan, ...], ...] = (),
) -> list[FacePlan]:
    """The face pairs scored by the SOCP at every occupied cell's measured contacts.

    Etas are filled (infeasible cells at the worst feasible eta), rounded to solver tolerance and
    min-max normalised over every pair together; unoccupied cells score 0 (no surface was
    measured there). The scores are the priority, and ``cell_eta`` holds every feasible eta.

    ``along``: the same face pairs where the task has taken them further (a turn's later samples,
    :func:`~service.planner.sequence.turn_motions`: their gravity and environment contacts, the
    same grid and cloud). A cell's eta is then its least over ``face_plans`` and each of them, and
    it is feasible where it is in every one: what the grasp can do at the hardest point of the turn.
    """
    found = []
    for k, fp in enumerate(face_plans):
        cells = np.argwhere(fp.occupied)
        eta, ok, contacts = cell_etas(fp, cells, noise, params)
        for later in along:  # the same grid and cloud: the same contacts
            eta_k, ok_k, _ = cell_etas(later[k], cells, noise, params, contacts)
            eta, ok = np.minimum(eta, eta_k), ok & ok_k
        found.append((cells, eta, ok))
    eta_all = np.concatenate([e for _, e, _ in found])
    ok_all = np.concatenate([o for _, _, o in found])
    norm = min_max(np.round(fill_infeasible(eta_all, ok_all), ETA_DIGITS), ETA_TIE) if eta_all.size else eta_all
    out, offset = [], 0
    for fp, (cells, eta, ok) in zip(face_plans, found, strict=True):
        scores, cell_eta = np.zeros(fp.occupied.shape), np.full(fp.occupied.shape, np.nan)
        n = cells.shape[0]
        scores[cells[:, 0], cells[:, 1]] = norm[offset : offset + n]
        cell_eta[cells[:, 0], cells[:, 1]] = np.where(ok, eta, np.nan)
        offset += n
        out.append(fp.scored(scores).reranked(scores, cell_eta))
    return out


def scored_plans(
    setup: PlanSetup, scorer: PairScorer, opts: PlanOptions, lap: Callable[[str], None] = lambda stage: None
) -> tuple[list[FacePlan], PairScorer, str | None]:
    """The face pairs scored as a plan scores them: the one path of the planner and of FGE.

    Inside the scorer's training envelope (:func:`~service.planner.faces.scorer_for`), the
    scorer's cell scores, then the exact re-rank of ``opts.rerank`` cells; outside it,
    :func:`exact_plans`. ``lap`` is called after ``score`` and after ``rerank``.

    Returns:
        The scored pairs, the scorer that scored them (the SOCP outside the envelope) and the
        reason when it is not the one asked for.
    """
    used, reason = scorer_for(setup, scorer, opts.params)
    if reason is not None:
        plans = exact_plans(setup.faces, setup.cloud.noise, opts.params)
        lap("score")
        lap("rerank")
        return plans, used, reason
    plans = [fp.scored(cells) for fp, cells in zip(setup.faces, score_cells(setup, used), strict=True)]
    lap("score")
    plans = rerank(plans, opts.rerank, setup.cloud.noise, opts.params, opts.threshold)
    lap("rerank")
    return plans, used, None
