"""The exact SOCP where the network is not enough: on cells' measured contacts, and the re-rank.

* :func:`cell_etas`: the SOCP eta of cells' finger contacts on the measured surface
  (:func:`~service.planner.contacts.cell_contacts`, pads parallel: inward normals ``+-y`` of
  {O}), one batched solve per face pair. FGE scores a plan against these (issue #12's exact
  re-rank and :func:`~service.planner.fge.fge_trial` both call it).
* :func:`rerank`: the network's ``k`` best occupied cells over every face pair, solved exactly
  and put first in the order of their eta (issue #12): a network good to a Spearman of 0.95
  still swaps near-equal cells, and the exact metric on a handful of them costs a few
  milliseconds (docs/planner.md measures the curve). The cells' scores, and so the region, stay
  the network's; what changes is the order the poses are tried in (``priority``), and the poses
  of those cells carry their exact eta.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from screwmetric.socp.fast import solve_batch
from screwmetric.socp.normalise import ETA_DIGITS, ETA_TIE, min_max
from screwmetric.socp.problem import MetricParams
from service.planner.contacts import cell_contacts
from service.planner.faces import FacePlan

Array = NDArray[np.float64]

#: Priority of a re-ranked cell the SOCP finds infeasible: after every other cell.
INFEASIBLE_PRIORITY = -1.0
#: Re-ranked feasible cells get ``RERANKED_PRIORITY + normalised eta``: before every other cell
#: (network scores lie in [0, 1]).
RERANKED_PRIORITY = 2.0


def cell_etas(
    fp: FacePlan, cells: NDArray[np.int64], noise: float | None, params: MetricParams
) -> tuple[Array, NDArray[np.bool_], Array]:
    """The SOCP at ``cells``' measured finger contacts.

    Args:
        fp: The face pair.
        cells: ``(ci, cj)``, shape (M, 2).
        noise: The depth noise the box fit measured, metres (widens the contacts' layer), or ``None``.
        params: SOCP parameters.

    Returns:
        ``(eta, feasible, contacts)``: shapes (M,) in N m (meaningless where infeasible), (M,)
        and (M, 2, 3) in {O}.
    """
    contacts = cell_contacts(fp.face_cloud(noise), cells).contacts
    if cells.shape[0] == 0:
        return np.zeros(0), np.zeros(0, dtype=bool), contacts
    normals = np.broadcast_to(fp.grid.normals[:1], contacts.shape)
    result = solve_batch(contacts, normals, fp.screw.l, fp.env_points, fp.env_normals, params)
    return np.asarray(result.eta, dtype=np.float64), np.asarray(result.feasible, dtype=bool), contacts


def rerank(face_plans: list[FacePlan], k: int, noise: float | None, params: MetricParams) -> list[FacePlan]:
    """The face pairs with the network's ``k`` best occupied cells re-ranked by the SOCP.

    The ``k`` cells with the highest scores over every pair (ties: the pair and cell order) get
    ``priority = RERANKED_PRIORITY + eta'``, ``eta'`` their etas rounded to solver tolerance and
    min-max normalised among the feasible ones (all 1 when they tie; the poses' order then falls
    back on the scores), or :data:`INFEASIBLE_PRIORITY` when infeasible; every other cell keeps
    its score as priority.
    ``cell_eta`` holds the etas (NaN elsewhere and where infeasible).

    Args:
        face_plans: Scored face pairs.
        k: Cells to solve; 0 returns ``face_plans`` unchanged.
        noise: The measured depth noise, metres, or ``None``.
        params: SOCP parameters.
    """
    if k <= 0:
        return face_plans
    found = [(fp.scores[fp.occupied], np.argwhere(fp.occupied)) for fp in face_plans]
    scores = np.concatenate([s for s, _ in found])
    owner = np.concatenate([np.full(len(s), i) for i, (s, _) in enumerate(found)])
    cells = np.concatenate([c for _, c in found])
    top = np.argsort(-scores, kind="stable")[:k]
    etas, feasible = np.full(top.shape[0], np.nan), np.zeros(top.shape[0], dtype=bool)
    for i, fp in enumerate(face_plans):
        mine = np.flatnonzero(owner[top] == i)
        if mine.size:
            etas[mine], feasible[mine], _ = cell_etas(fp, cells[top[mine]], noise, params)
    norm = np.full(top.shape[0], INFEASIBLE_PRIORITY)
    if feasible.any():
        norm[feasible] = RERANKED_PRIORITY + min_max(np.round(etas[feasible], ETA_DIGITS), ETA_TIE)
    out = []
    for i, fp in enumerate(face_plans):
        priority, cell_eta = fp.scores.copy(), np.full(fp.scores.shape, np.nan)
        mine = np.flatnonzero(owner[top] == i)
        ci, cj = cells[top[mine]].T
        priority[ci, cj] = norm[mine]
        cell_eta[ci, cj] = np.where(feasible[mine], etas[mine], np.nan)
        out.append(fp.reranked(priority, cell_eta))
    return out
