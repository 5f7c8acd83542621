"""Scoring a grid of contact pairs for one task screw: by the metric network or by the SOCP."""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from models.features import pair_features
from models.registry import LoadedModel
from screwmetric.geometry.screw import Screw
from screwmetric.socp.fast import solve_batch
from screwmetric.socp.normalise import fill_infeasible
from screwmetric.socp.problem import MetricParams

Array = NDArray[np.float64]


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
