"""Scoring a grid of contact pairs for one task screw: by the metric network or by the SOCP.

:func:`choose_scorer` keeps the network to what it knows (issue #12): a face pair whose box, or a
screw whose axis, lies outside the network's training envelope (the model card's ``envelope``,
:class:`~models.envelope.TrainingEnvelope`), or environment contacts other than the pivot-edge
ends its data held, are scored by the exact SOCP instead, and the plan says why.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from models.envelope import TrainingEnvelope
from models.features import pair_features
from models.registry import LoadedModel
from screwmetric.geometry.screw import Screw
from screwmetric.geometry.vectors import cross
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
        raw = model.card.get("envelope")
        #: What the network was trained on (``None``: the card states no envelope, nothing is checked).
        self.envelope = None if raw is None else TrainingEnvelope.from_dict(raw)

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


#: An environment contact counts as a pivot edge's end when it lies this close to the screw's
#: axis and to the box's bottom face, metres (the only environment contacts of the training data).
PIVOT_CONTACT_TOLERANCE = 0.01


def envelope_violations(envelope: TrainingEnvelope, extents: Array, screw: Screw, env_points: Array) -> list[str]:
    """Why one face pair's task lies outside a network's training envelope (empty: inside).

    Args:
        envelope: The network's training envelope.
        extents: The box's sides in the pair's {O} ``(x, y, z)``, metres (``y``: the jaw side).
        screw: The task screw in {O}.
        env_points: Environment contacts in {O}, shape (E, 3), metres.
    """
    out = envelope.box_violations(extents)
    l, m = np.asarray(screw.l, dtype=np.float64), np.asarray(screw.m, dtype=np.float64)
    reason = envelope.axis_violation(float(np.linalg.norm(m)))  # |m| = the axis' distance from the origin
    if reason is not None:
        out.append(reason)
    if env_points.shape[0]:
        foot = cross(l, m)  # the axis' point nearest the origin (l a unit vector)
        off_axis = np.linalg.norm(cross(env_points - foot, l), axis=1)
        above_bottom = np.abs(env_points[:, 2] + 0.5 * float(extents[2]))
        pivot_ends = (
            envelope.env_contacts == "pivot_edge_ends"
            and env_points.shape[0] <= 2
            and bool(np.all(off_axis <= PIVOT_CONTACT_TOLERANCE))
            and bool(np.all(above_bottom <= PIVOT_CONTACT_TOLERANCE))
        )
        if not pivot_ends:
            out.append(
                f"{env_points.shape[0]} environment contacts that are not the ends of a pivot edge on the "
                "support (the network never sees environment contacts; its data held only those)"
            )
    return out
