"""The face profiles the edge fit models, its design, and the least-squares solves of each candidate.

The model (:mod:`screwmetric.geometry.edges`' docstring): near a box face, the projections of the
points on the axis are a seen face's spike ``A * N(x; h, s)``, the plateau ``B * Phi((h - x) / s)``
of the faces that end there, or a round body's wall and cap. Per bin the model is linear in its
coefficients for fixed ``(h, s)``, so the design (every candidate face offset ``h`` and noise
``s``, every bin, every profile) is built once, and each candidate's fit is a 2 x 2 solve.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.special import ndtr

from screwmetric.compiled import compiled

Array = NDArray[np.float64]

#: Histogram bin width of the fit, metres.
BIN = 0.0005
#: The fit window reaches this far inside the robust extreme, metres ...
WINDOW_IN = 0.014
#: ... and this far outside it.
WINDOW_OUT = 0.006
#: Faces are tried from this far inside the robust extreme to :data:`WINDOW_OUT` outside it.
FACE_IN = 0.008
#: Step of the face positions tried, metres.
H_STEP = 0.00025
#: Noise standard deviations tried, metres (sensor noise, plus the blur of a face a little
#: tilted against the axis).
SIGMAS = np.array([0.0002, 0.0004, 0.0007, 0.001, 0.0014, 0.002, 0.0028, 0.004])

#: Column subsets of (spike, plateau, wall, disc) tried for the non-negative least squares: a flat
#: face and what ends there, a round body's wall and cap, and the mixtures of one of each.
SUBSETS = ((0, 1), (2, 3), (0,), (1,), (2,), (3,))
SUBSET_SIZES = np.array([len(subset) for subset in SUBSETS], dtype=np.float64)


def _phi(u: Array) -> Array:
    return np.asarray(np.exp(-0.5 * u * u) / np.sqrt(2.0 * np.pi), dtype=np.float64)


def _g(u: Array) -> Array:
    """Antiderivative of the normal CDF: ``G(u) = u Phi(u) + phi(u)``."""
    return np.asarray(u * ndtr(u) + _phi(u), dtype=np.float64)


#: Gauss-Hermite nodes and weights (probabilists') that blur the curved profiles by the noise.
_GH_NODES, _GH_WEIGHTS = np.polynomial.hermite_e.hermegauss(24)
_GH_WEIGHTS = _GH_WEIGHTS / _GH_WEIGHTS.sum()


def _curved_profiles(edges: Array, h: Array, s: Array) -> tuple[Array, Array]:
    """Bin masses of the two curved edges, blurred by the noise: shapes (H, S, bins).

    Near where a round body ends at ``h`` its wall's points pile up as ``(h - x)^(-1/2)`` (the
    arcsine law of a circle seen along a diameter) and its cap's (a disc seen from above) thin
    out as ``(h - x)^(1/2)``; their integrals are ``-2 (h - x)^(1/2)`` and ``-(2/3)(h - x)^(3/2)``,
    evaluated at the bin edges shifted by Gauss-Hermite nodes of the noise.
    """
    d = h[:, None, None, None] - edges[None, None, :, None] - s[None, :, None, None] * _GH_NODES  # (H, S, E, Q)
    d = np.maximum(d, 0.0)
    wall = (-2.0 * np.sqrt(d)) @ _GH_WEIGHTS
    disc = (-(2.0 / 3.0) * d * np.sqrt(d)) @ _GH_WEIGHTS
    # masses per bin, scaled to a plateau-like magnitude 14 mm inside (unit-free columns condition the fit)
    wall_mass, disc_mass = np.diff(wall, axis=-1), np.diff(disc, axis=-1)
    return wall_mass / np.sqrt(BIN), disc_mass / BIN**1.5


@lru_cache(maxsize=1)
def fit_design() -> tuple[Array, Array, Array]:
    """The fit's design, the same for every face (bins and candidates are relative to the window).

    Returns:
        ``(h, design, solvers)``: candidate offsets ``h`` from the window's inner edge, shape (H,);
        the design, shape (H, S, bins, 4); and per column subset of :data:`SUBSETS` the inverse of
        its Gram matrix padded with zeros to 4 x 4, shape (subsets, H, S, 4, 4), so that
        ``solvers @ (design^T y)`` is every subset's least-squares solution at once.
    """
    n_bins = round((WINDOW_IN + WINDOW_OUT) / BIN)
    edges = BIN * np.arange(n_bins + 1, dtype=np.float64)
    h = np.arange(WINDOW_IN - FACE_IN, WINDOW_IN + WINDOW_OUT, H_STEP)
    s = SIGMAS
    u = (edges[None, None, :] - h[:, None, None]) / s[None, :, None]  # (H, S, bins + 1)
    cdf = ndtr(u)
    spike = cdf[:, :, 1:] - cdf[:, :, :-1]
    g = _g(-u)
    plateau = (s[None, :, None] / BIN) * (g[:, :, :-1] - g[:, :, 1:])
    wall, disc = _curved_profiles(edges, h, s)
    design = np.stack([spike, plateau, wall, disc], axis=-1)
    gram = np.einsum("hsbi,hsbj->hsij", design, design)
    solvers = np.zeros((len(SUBSETS), *gram.shape))
    for k, subset in enumerate(SUBSETS):
        idx = np.array(subset, dtype=np.int64)
        sub = gram[:, :, idx[:, None], idx[None, :]] + 1e-12 * np.eye(idx.shape[0])
        solvers[k][:, :, idx[:, None], idx[None, :]] = np.linalg.inv(sub)
    return h, design, solvers


@lru_cache(maxsize=1)
def design_by_bin() -> Array:
    """The design as one (bins, H * S * columns) matrix: every face's products in one matmul."""
    design = fit_design()[1]
    return np.ascontiguousarray(np.moveaxis(design, 2, 0).reshape(design.shape[2], -1))


#: Per subset of :data:`SUBSETS`: its first and second column (-1 where it has only one).
SUBSET_COLUMNS = np.array([(*subset, -1)[:2] for subset in SUBSETS], dtype=np.int64)


@compiled
def solve_subsets(
    solvers: Array, rhs: Array, yy: Array, variance: Array, penalty: Array, columns: NDArray[np.int64]
) -> tuple[Array, Array, Array]:  # pragma: no cover - compiled
    """Every subset's least-squares fit on its own columns, scored; the spike's and plateau's coefficients.

    Subsets hold one or two columns, so each solve ``solvers @ rhs`` is a 2 x 2 or 1 x 1 product
    written out, and the residual of a least-squares fit is ``y^T y - coef . rhs``. The score is
    the residual over the window's Poisson variance plus the subset's ``penalty`` (BIC-like), and
    ``inf`` where a coefficient would be negative.

    Args:
        solvers: Shape (subsets, H, S, 4, 4) (:func:`fit_design`).
        rhs: ``design^T y``, shape (W, H, S, 4).
        yy: ``y^T y`` per window, shape (W,).
        variance: Each window's mean count (at least 1), shape (W,).
        penalty: Each subset's model penalty, shape (subsets,).
        columns: :data:`SUBSET_COLUMNS`.

    Returns:
        ``(score, spike, plateau)``, each shape (W, subsets, H, S); the coefficients are 0 where
        the subset lacks them.
    """
    n_w, n_h, n_s = rhs.shape[0], rhs.shape[1], rhs.shape[2]
    n_k = columns.shape[0]
    score = np.empty((n_w, n_k, n_h, n_s))
    spike = np.zeros((n_w, n_k, n_h, n_s))
    plateau = np.zeros((n_w, n_k, n_h, n_s))
    for w in range(n_w):
        for k in range(n_k):
            i, j = columns[k, 0], columns[k, 1]
            for h in range(n_h):
                for q in range(n_s):
                    ri = rhs[w, h, q, i]
                    if j >= 0:
                        rj = rhs[w, h, q, j]
                        ci = solvers[k, h, q, i, i] * ri + solvers[k, h, q, i, j] * rj
                        cj = solvers[k, h, q, j, i] * ri + solvers[k, h, q, j, j] * rj
                        explained = ci * ri
                        explained += cj * rj
                        ok = ci >= 0.0 and cj >= 0.0
                    else:
                        cj = 0.0
                        ci = solvers[k, h, q, i, i] * ri
                        explained = ci * ri
                        ok = ci >= 0.0
                    score[w, k, h, q] = (yy[w] - explained) / variance[w] + penalty[k] if ok else np.inf
                    for column, coef in ((i, ci), (j, cj)):
                        if column == 0:
                            spike[w, k, h, q] = coef
                        elif column == 1:
                            plateau[w, k, h, q] = coef
    return score, spike, plateau
