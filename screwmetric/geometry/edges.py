"""Where a box's faces are, from a noisy partial cloud: a fit that models the sensor noise.

The min/max of the points along a box axis grows with the noise and with the number of points
(the extreme of N Gaussian draws is about ``sigma * sqrt(2 ln N)`` out: 4.5 sigma at 20,000
points, per side). A trimmed quantile is no cure: a seen face holds a fraction of the points, so
any fixed quantile lands in its noise tail. Instead, near each extreme the projections of the
points on the axis are modelled as what a face does there, blurred by Gaussian noise of
standard deviation ``s``:

* a **seen face** perpendicular to the axis at ``h`` gives a spike of points:
  ``A * N(x; h, s)``;
* the faces that **end** there (the face itself unseen, or seen at a slant) give a plateau that
  stops at ``h``: ``B * Phi((h - x) / s)``.

(No constant for strays: the outlier filter has removed them, and a constant lets rows of a
sparse scan pass for background and move the face inwards.) Per bin of width ``w`` (counts
``y_j`` over ``[b_j, b_j + w]``) the model is linear in ``(A, B) >= 0`` for fixed ``(h, s)``::

    y_j ~ A [Phi((b_j + w - h) / s) - Phi((b_j - h) / s)]
        + B (s / w) [G((h - b_j) / s) - G((h - b_j - w) / s)],      G(u) = u Phi(u) + phi(u)

so the fit is a grid search over ``h`` (every :data:`H_STEP`) and ``s`` (:data:`SIGMAS`) with a
non-negative least-squares solve per candidate, all candidates at once. Both shapes put the face
at ``h`` itself, so the estimate has no noise-dependent bias by construction; docs/geometry.md
gives the measured bias at sigma = 0.5, 1 and 2 mm. The fitted ``s`` is a measurement of the
depth noise, reported in the plan response.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from screwmetric.compiled import compiled
from screwmetric.geometry.edge_profiles import (
    BIN,
    SIGMAS,
    SUBSET_COLUMNS,
    SUBSET_SIZES,
    WINDOW_IN,
    design_by_bin,
    fit_design,
    solve_subsets,
)

Array = NDArray[np.float64]

#: Quantile of the projections taken as the robust extreme (1 % of points may lie beyond: strays
#: the filter left, or a seen face's noise tail).
EXTREME_QUANTILE = 0.01
#: Bin of the density profile that places the windows, metres (at the fit's scale) ...
ANCHOR_BIN = 0.002
#: ... where a bin holding this fraction of the median bin's points still counts as the body.
ANCHOR_FRACTION = 0.25
#: The extremes are quantiles of at most this many points (a fixed stride through the cloud).
QUANTILE_SAMPLE = 4096
#: Each coefficient of a model costs this many times BIC's ``ln(bins)``: twice, since the face's
#: place and blur are searched too (a broad spike beside a plateau can pass for a shifted edge).
MODEL_PENALTY = 2.0
#: Fewer points than this in the window: the robust extreme is returned as it is.
MIN_WINDOW_POINTS = 30


class FaceFit(NamedTuple):
    """One fitted face.

    Attributes:
        position: Where the face is along the axis, metres.
        sigma: The fitted noise standard deviation, metres (NaN when not fitted).
        spike: Points the fit puts on the face itself (``A``).
        plateau: Plateau level, points per bin (``B``).
    """

    position: float
    sigma: float
    spike: float
    plateau: float


@compiled
def _window_histograms(
    values: Array, upper_start: float, lower_start: float, bin_width: float, n_bins: int
) -> tuple[Array, Array, int, int]:  # pragma: no cover - compiled
    """Both fit windows' histograms along one axis, in one pass over the projections.

    The upper window holds ``values >= upper_start``, binned by ``bin_width`` from
    ``upper_start``; the lower one is the upper window of ``-values`` from ``lower_start``.
    Values past the last of ``n_bins`` bins are left out of a histogram but counted in its size.

    Returns:
        ``(upper, lower, upper_size, lower_size)``: counts as floats, shape (n_bins,) each, and
        how many values each window holds.
    """
    upper, lower = np.zeros(n_bins), np.zeros(n_bins)
    n_upper, n_lower = 0, 0
    for v in values:
        if v >= upper_start:
            n_upper += 1
            b = int((v - upper_start) / bin_width)
            if b < n_bins:
                upper[b] += 1.0
        if -v >= lower_start:
            n_lower += 1
            b = int((-v - lower_start) / bin_width)
            if b < n_bins:
                lower[b] += 1.0
    return upper, lower, n_upper, n_lower


@compiled
def _density_profile(values: Array, bin_width: float) -> tuple[float, NDArray[np.int64]]:  # pragma: no cover - compiled
    """``(lo, counts)``: the lowest value and the counts of ``values`` in bins of ``bin_width`` from it."""
    lo, hi = values[0], values[0]
    for v in values:
        lo = min(lo, v)
        hi = max(hi, v)
    counts = np.zeros(int((hi - lo) / bin_width) + 1, dtype=np.int64)
    for v in values:
        counts[int((v - lo) / bin_width)] += 1
    return lo, counts


class _Search(NamedTuple):
    """The grid search of a batch of fit windows (:func:`_search`).

    Attributes:
        score: Model score per window, subset, face offset and noise level, shape
            (W, subsets, H, S); ``inf`` where a coefficient would be negative.
        spike: The spike's coefficient ``A``, same shape.
        plateau: The plateau's coefficient ``B``, same shape.
        tops: Each window's robust extreme, metres.
        sizes: Points in each window.
    """

    score: Array
    spike: Array
    plateau: Array
    tops: list[float]
    sizes: list[int]


def _search(columns: list[Array], extremes: list[tuple[float, float]]) -> _Search:
    """Score every candidate face of each axis, all faces in one batch.

    Per axis (its projections ``columns[k]``, its robust extremes ``(bottom, top)``) the windows
    are the upper face's, values >= ``top - WINDOW_IN``, and the lower face's, fitted as the upper
    face of ``-values`` (its top ``-bottom``): windows ``2 k`` and ``2 k + 1``. Values past a
    window's top plus ``WINDOW_OUT`` are left out. The histograms are stacked, so the whole
    grid search is a few array operations however many faces there are.
    """
    _, design, solvers = fit_design()
    n_bins = design.shape[2]
    hist = np.zeros((2 * len(columns), n_bins))
    sizes, tops = [], []
    for k, (values, (bottom, top)) in enumerate(zip(columns, extremes, strict=True)):
        hist[2 * k], hist[2 * k + 1], n_upper, n_lower = _window_histograms(
            values, top - WINDOW_IN, -bottom - WINDOW_IN, BIN, n_bins
        )
        sizes += [int(n_upper), int(n_lower)]
        tops += [top, -bottom]
    n_h, n_s, _, n_c = design.shape
    rhs = (hist @ design_by_bin()).reshape(hist.shape[0], n_h, n_s, n_c)  # (W, H, S, columns)
    # Model choice (BIC-like, Poisson variance ~ the mean count): a spike must earn its parameters,
    # or shot noise on a plateau's edge passes for a face.
    variance = np.maximum(hist.mean(axis=1), 1.0)
    penalty = MODEL_PENALTY * np.log(n_bins) * SUBSET_SIZES
    score, spike, plateau = solve_subsets(solvers, rhs, np.sum(hist * hist, axis=1), variance, penalty, SUBSET_COLUMNS)
    return _Search(score, spike, plateau, tops, sizes)


def _best(search: _Search, w: int, sigma_range: tuple[float, float] | None = None) -> FaceFit:
    """Window ``w``'s best face, with noise levels only in ``sigma_range`` (metres) when given.

    A window with fewer than :data:`MIN_WINDOW_POINTS` points, or no feasible candidate, returns
    its robust extreme with ``sigma`` NaN.
    """
    lo, hi = (-np.inf, np.inf) if sigma_range is None else (sigma_range[0] - 1e-12, sigma_range[1] + 1e-12)
    k, i, j, finite = _best_candidate(search.score[w], SIGMAS, lo, hi)
    top = search.tops[w]
    if search.sizes[w] < MIN_WINDOW_POINTS or not finite:
        return FaceFit(top, float("nan"), 0.0, 0.0)
    h = fit_design()[0]
    a, b = search.spike[w, k, i, j], search.plateau[w, k, i, j]
    return FaceFit(float(top - WINDOW_IN + h[i]), float(SIGMAS[j]), float(a), float(b))


@compiled
def _best_candidate(
    score: Array, sigmas: Array, lo: float, hi: float
) -> tuple[int, int, int, bool]:  # pragma: no cover - compiled
    """``(subset, offset, sigma, finite)``: the least ``score`` (subsets, offsets, sigmas), in one call.

    Only noise levels within ``[lo, hi]`` compete when any does (else all); the first of equal
    scores wins, and a NaN wins at once, as ``np.argmin`` over the masked array chooses; ``finite``
    says whether the winner's score is finite.
    """
    allowed = np.empty(sigmas.shape[0], np.bool_)
    any_allowed = False
    for j in range(sigmas.shape[0]):
        allowed[j] = lo <= sigmas[j] and hi >= sigmas[j]
        any_allowed = any_allowed or allowed[j]
    best, at = np.inf, (0, 0, 0)
    for k in range(score.shape[0]):
        for i in range(score.shape[1]):
            for j in range(score.shape[2]):
                v = score[k, i, j] if allowed[j] or not any_allowed else np.inf
                if np.isnan(v):
                    return k, i, j, False
                if v < best:
                    best, at = v, (k, i, j)
    return at[0], at[1], at[2], bool(np.isfinite(best))


def _extremes(proj: Array) -> tuple[float, float]:
    """``(bottom, top)``: the robust extremes of the projections on an axis, which place the fit windows.

    Each extreme is the :data:`EXTREME_QUANTILE` quantile, or the end of the
    body's density profile (the outermost :data:`ANCHOR_BIN` bin holding :data:`ANCHOR_FRACTION`
    of the points of the bin the lower-quartile point falls in) where that is further in. The
    lower face is fitted as the upper face of ``-proj``. One compiled call
    (:func:`_extremes_kernel`): as numpy, about forty calls of a few microseconds each.
    """
    bottom, top = _extremes_kernel(proj, QUANTILE_SAMPLE, EXTREME_QUANTILE, ANCHOR_BIN, ANCHOR_FRACTION)
    return float(bottom), float(top)


@compiled
def _extremes_kernel(
    proj: Array, sample_size: int, quantile: float, anchor_bin: float, anchor_fraction: float
) -> tuple[float, float]:  # pragma: no cover - compiled
    """:func:`_extremes` on ``proj`` (N,), N >= 1, with its constants as arguments."""
    sample = proj[:: max(1, proj.shape[0] // sample_size)]
    n = sample.shape[0]
    k_lo = min(n - 1, int(np.ceil(quantile * (n - 1))))
    k_hi = max(k_lo, int(np.floor((1.0 - quantile) * (n - 1))))
    part = np.partition(sample, np.array([k_lo, k_hi]))  # the two order statistics, no full sort
    bottom, top = part[k_lo], part[k_hi]
    # A tail of strays can hold more than the quantile's share (a thin object's fan of flying
    # pixels): the window is then placed where the body's density ends, not where the tail does.
    lo, counts = _density_profile(proj, anchor_bin)
    ordered = np.sort(counts)
    # the body's level: the count of the bin the lower-quartile point falls in (many sparse tail
    # bins would pull a plain median of the bins down to the tail's level; a seen face's dense
    # layer would lift the median point's bin above the faces that end at the other side)
    cumulative = np.cumsum(ordered)
    level = float(ordered[np.searchsorted(cumulative, 0.25 * cumulative[-1])])
    first, last = -1, -1
    for i in range(counts.shape[0]):
        if counts[i] >= anchor_fraction * level:
            if first < 0:
                first = i
            last = i
    if first >= 0:
        top = min(top, lo + (last + 1) * anchor_bin)
        bottom = max(bottom, lo + first * anchor_bin)
    return bottom, top


def _scaled(fit: FaceFit, scale: float, sign: float = 1.0) -> FaceFit:
    return FaceFit(sign * fit.position * scale, fit.sigma * scale, fit.spike, fit.plateau)


def fit_face_pair(
    proj: Array, scale: float = 1.0, sigma_range: tuple[float, float] | None = None
) -> tuple[FaceFit, FaceFit]:
    """The lower and upper faces along one axis: where the points' projections begin and end.

    The robust extremes are the :data:`EXTREME_QUANTILE` and ``1 - EXTREME_QUANTILE`` quantiles
    (of at most :data:`QUANTILE_SAMPLE` points taken at a fixed stride: they only place the window);
    each face is fitted in the window from :data:`WINDOW_IN` inside to ``WINDOW_OUT`` outside
    its extreme (module docstring). A window with fewer than :data:`MIN_WINDOW_POINTS` points
    returns the extreme itself, with ``sigma`` NaN.

    The fit is scale-free (the model depends on ``(x - h) / s`` alone), so a sparse cloud is fitted
    with every length of the fit (bins, windows, face steps, noise levels) multiplied by
    ``scale``: the same model, seen at the resolution the cloud's sampling allows.

    Args:
        proj: Projections on the axis, shape (N,), N >= 1, metres.
        scale: Length scale of the fit, >= 1 (:func:`fit_scale`).
        sigma_range: Only noise levels in ``[lo, hi]`` metres are tried (:func:`fit_faces`).

    Returns:
        ``(lower, upper)``.
    """
    scaled = proj / scale
    search = _search([scaled], [_extremes(scaled)])
    band = None if sigma_range is None else (sigma_range[0] / scale, sigma_range[1] / scale)
    upper, lower = _best(search, 0, band), _best(search, 1, band)
    return _scaled(lower, scale, -1.0), _scaled(upper, scale)


#: Point spacing on the surface at which the fit runs at its own resolution (scale 1), metres:
#: about that of 20,000 points on a 16 x 7 x 21 cm box.
REFERENCE_SPACING = 0.0025


def fit_scale(spacing: float) -> float:
    """The fit's length scale for a cloud whose points are ``spacing`` metres apart on the surface."""
    return float(max(1.0, spacing / REFERENCE_SPACING))


#: A face whose fitted noise is more than this factor off the cloud's is fitted again within it.
SIGMA_FACTOR = 1.5


def fit_faces(proj: Array, scale: float = 1.0) -> tuple[list[tuple[FaceFit, FaceFit]], float | None]:
    """Both faces along each column of ``proj`` (N, K), with one noise level for the cloud.

    The sensor's noise is much the same on every face, while an edge alone pins its blur down
    poorly (a broad spike beside a plateau can pass for a shifted edge). So the faces are fitted
    freely, the cloud's noise is the median fitted ``sigma`` weighted by the points each face's
    spike holds (the best-seen faces count most; all faces alike when none has a spike), and any
    face whose ``sigma`` is more than
    :data:`SIGMA_FACTOR` off it is fitted again with ``sigma`` held within that factor.

    Args:
        proj: Projections of the points on K axes, shape (N, K), metres.
        scale: Length scale of the fit (:func:`fit_scale`).

    Returns:
        Per axis ``(lower, upper)``, and the cloud's noise in metres (``None`` when no face was
        fitted).
    """
    scaled = [np.ascontiguousarray(proj[:, k]) / scale for k in range(proj.shape[1])]
    search = _search(scaled, [_extremes(values) for values in scaled])
    free = [_best(search, w) for w in range(2 * len(scaled))]  # per axis: upper, then lower (as an upper of -proj)
    finite = [f for f in free if np.isfinite(f.sigma)]
    noise = None
    if finite:
        sigmas = np.array([f.sigma for f in finite])
        weights = np.array([f.spike for f in finite])
        if weights.sum() <= 0.0:
            weights = np.ones_like(weights)
        order = np.argsort(sigmas)
        cumulative = np.cumsum(weights[order])
        noise = float(sigmas[order][int(np.searchsorted(cumulative, 0.5 * cumulative[-1]))])
        band = (noise / SIGMA_FACTOR, noise * SIGMA_FACTOR)
        for index, fit in enumerate(free):
            if np.isfinite(fit.sigma) and not band[0] <= fit.sigma <= band[1]:
                free[index] = _best(search, index, band)  # the same candidates, scored once
    out = [(_scaled(free[2 * k + 1], scale, -1.0), _scaled(free[2 * k], scale)) for k in range(proj.shape[1])]
    return out, None if noise is None else noise * scale
