"""Ranking metrics of a scorer against SOCP labels, per group (one cuboid and one screw)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray


def rankdata(values: ArrayLike) -> NDArray[np.float64]:
    """Ranks 1..n with ties given their average rank (as ``scipy.stats.rankdata``), shape (n,)."""
    v = np.asarray(values, dtype=np.float64)
    order = np.argsort(v, kind="mergesort")
    sorted_v = v[order]
    ranks = np.empty(v.shape[0])
    ranks[order] = np.arange(1, v.shape[0] + 1)
    # Average the ranks of tied runs.
    _, start, counts = np.unique(sorted_v, return_index=True, return_counts=True)
    for s, c in zip(start, counts, strict=True):
        if c > 1:
            ranks[order[s : s + c]] = s + (c + 1) / 2.0
    return ranks


def spearman(a: ArrayLike, b: ArrayLike) -> float:
    """Spearman rank correlation of two equal-length vectors (NaN when either is constant)."""
    ra, rb = rankdata(a), rankdata(b)
    ra -= ra.mean()
    rb -= rb.mean()
    denom = float(np.sqrt((ra * ra).sum() * (rb * rb).sum()))
    return float((ra * rb).sum() / denom) if denom > 0 else float("nan")


def top_k_fraction(labels: ArrayLike, scores: ArrayLike, k: int = 10) -> float:
    """Best label among the ``k`` highest scores, as a fraction of the best label overall.

    With labels min-max normalised per group (best = 1) this is the label of the best of the
    scorer's top k: 1.0 means the scorer's top k holds the optimum.
    """
    lab = np.asarray(labels, dtype=np.float64)
    top = np.argsort(-np.asarray(scores, dtype=np.float64), kind="stable")[:k]
    best = float(lab.max())
    return float(lab[top].max() / best) if best > 0 else float("nan")


class GroupMetrics(NamedTuple):
    """Ranking quality over groups.

    Attributes:
        spearman_median: Median over groups of the Spearman correlation.
        top10_fraction_median: Median over groups of :func:`top_k_fraction` with k = 10.
        groups: Number of groups.
        spearman: Per-group values, shape (groups,).
        top10_fraction: Per-group values, shape (groups,).
    """

    spearman_median: float
    top10_fraction_median: float
    groups: int
    spearman: NDArray[np.float64]
    top10_fraction: NDArray[np.float64]


def group_metrics(groups: ArrayLike, labels: ArrayLike, scores: ArrayLike) -> GroupMetrics:
    """Spearman and top-10 fraction per group, and their medians.

    Args:
        groups: Group id per row, shape (N,).
        labels: SOCP labels per row, shape (N,), normalised per group.
        scores: Scorer outputs per row, shape (N,).
    """
    g = np.asarray(groups)
    lab = np.asarray(labels, dtype=np.float64)
    sc = np.asarray(scores, dtype=np.float64)
    rho, top = [], []
    for gid in np.unique(g):
        mask = g == gid
        rho.append(spearman(lab[mask], sc[mask]))
        top.append(top_k_fraction(lab[mask], sc[mask], 10))
    rho_a, top_a = np.asarray(rho), np.asarray(top)
    return GroupMetrics(
        float(np.nanmedian(rho_a)) if rho_a.size else float("nan"),
        float(np.nanmedian(top_a)) if top_a.size else float("nan"),
        int(rho_a.size),
        rho_a,
        top_a,
    )
