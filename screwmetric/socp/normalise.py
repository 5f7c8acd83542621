"""Etas made comparable: infeasible pairs filled, ranges min-max normalised (DESIGN.md section 6).

One place for what the planner's scores, FGE and the training labels all do to SOCP etas.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: Ranges at or below this count as equal values in :func:`min_max` by default: float noise of
#: scores in [0, 1] (and of etas of about 1 N m), far below any difference the planner ranks by.
EQUAL_RANGE = 1e-12
#: Solver tolerance on eta, N m. Clarabel stops at a duality gap and residuals of 1e-8 (its
#: defaults, which both SOCP paths use: docs/socp.md), and the fast path agrees with the cvxpy
#: reference to 7.7e-11 N m over 200 random instances (``screwgrasp bench socp --n 200``): two
#: etas closer than this are one value as far as the solver can tell.
ETA_TOLERANCE = 1e-8
#: Etas are rounded to this many decimals (N m), one step of ``ETA_TOLERANCE``.
ETA_DIGITS = 8
#: A range of rounded etas up to this is a tie (every compared pair normalises to 1). Two etas
#: within ``ETA_TOLERANCE`` of each other can round one step apart, and the difference of two
#: rounded values carries float error of about 1e-17, so the bound sits half a step above one step.
ETA_TIE = 1.5 * ETA_TOLERANCE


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
