"""Scoring a grid of contact pairs for one task screw: by the metric network or by the SOCP."""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from models.features import pair_features
from models.registry import LoadedModel
from screwmetric.geometry.screw import Screw
from screwmetric.socp.fast import solve_batch
from screwmetric.socp.problem import MetricParams

Array = NDArray[np.float64]

#: Ranges at or below this count as equal values in :func:`min_max` by default: float noise of
#: scores in [0, 1] (and of etas of about 1 N m), far below any difference the planner ranks by.
EQUAL_RANGE = 1e-12


class PairScorer(Protocol):
    """Scores N contact pairs in {O} for one screw; higher is better; returns shape (N,)."""

    name: str

    def __call__(self, contacts: Array, normals: Array, screw: Screw, env_points: Array, env_normals: Array) -> Array:
        """Scores of (N, 2, 3) contacts with inward normals, for ``screw`` and the environment in {O}."""
        ...


class NetworkScorer:
    """The metric network: one batched forward pass (fast, approximate).

    Args:
        model: A loaded shipped model.
    """

    def __init__(self, model: LoadedModel) -> None:
        self.model = model
        self.name = model.name

    def __call__(self, contacts: Array, normals: Array, screw: Screw, env_points: Array, env_normals: Array) -> Array:
        """Network scores in [0, 1] (the network sees the screw's Plücker coordinates, not env)."""
        return self.model.score(pair_features(contacts, screw)).astype(np.float64)


class SocpScorer:
    """The SOCP itself (exact, one solve per pair): eta, infeasible pairs at the worst feasible eta.

    Args:
        params: Physical parameters.
    """

    name = "socp"

    def __init__(self, params: MetricParams | None = None) -> None:
        self.params = params or MetricParams()

    def __call__(self, contacts: Array, normals: Array, screw: Screw, env_points: Array, env_normals: Array) -> Array:
        """Eta per pair, N m; infeasible pairs take the worst feasible eta (all equal if none is)."""
        result = solve_batch(contacts, normals, screw.l, env_points, env_normals, self.params)
        return fill_infeasible(result.eta, result.feasible)


def fill_infeasible(eta: Array, feasible: NDArray[np.bool_]) -> Array:
    """Etas with every infeasible pair at the worst feasible eta (DESIGN.md section 6).

    Args:
        eta: SOCP eta per pair, shape (N,), N m (any value where infeasible).
        feasible: Whether each pair's SOCP is feasible, shape (N,).

    Returns:
        A new array, shape (N,), N m; all 0.0 when no pair is feasible.
    """
    worst = float(eta[feasible].min()) if feasible.any() else 0.0
    return np.where(feasible, eta, worst)


def min_max(values: Array, tie: float = EQUAL_RANGE) -> Array:
    """``(v - min) / (max - min)``, shape of ``values``; all ones when ``max - min <= tie``.

    Args:
        values: Scores or etas, shape (N,), N >= 1.
        tie: Largest range, in the units of ``values``, that counts as all values equal (a range
            within the noise of how they were computed must not become a score).
    """
    lo, hi = float(values.min()), float(values.max())
    return (values - lo) / (hi - lo) if hi - lo > tie else np.ones_like(values)
