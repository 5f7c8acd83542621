"""Ranking metrics of a scorer against SOCP labels, per group (one cuboid and one screw)."""

from __future__ import annotations

import warnings
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats


def spearman(a: ArrayLike, b: ArrayLike) -> float:
    """Spearman rank correlation of two equal-length vectors, shape (n,) each.

    ``scipy.stats.spearmanr``: ties take their average rank; NaN (without a warning) when either
    vector is constant.
    """
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", stats.ConstantInputWarning)
        return float(stats.spearmanr(x, y).statistic)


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
