"""The edge fit against faces whose position is known (screwmetric.geometry.edges)."""

import numpy as np
import pytest

from screwmetric.geometry.edge_profiles import FACE_IN
from screwmetric.geometry.edges import fit_face_pair, fit_faces, fit_scale


def seen_face(rng, h, sigma, n_face=4000, n_plateau=16000, length=0.16):
    """A face at ``h`` seen head-on (a spike) plus the faces that end there (a plateau)."""
    spike = rng.normal(h, sigma, n_face)
    plateau = rng.uniform(h - length, h, n_plateau) + rng.normal(0.0, sigma, n_plateau)
    return np.concatenate([spike, plateau])


@pytest.mark.parametrize("sigma", [0.0005, 0.001, 0.002])
def test_a_seen_face_is_found_at_its_place_whatever_the_noise(sigma):
    rng = np.random.default_rng(1)
    errors = [fit_face_pair(seen_face(rng, 0.035, sigma))[1].position - 0.035 for _ in range(5)]
    # min/max would be 3-4 sigma out; the fit is within a tenth of a millimetre on average
    assert abs(np.mean(errors)) < 1e-4
    assert np.max(np.abs(errors)) < 2.5e-4


@pytest.mark.parametrize("sigma", [0.0005, 0.001, 0.002])
def test_an_unseen_face_is_where_the_plateau_ends(sigma):
    rng = np.random.default_rng(2)
    errors = []
    for _ in range(8):
        edges_only = rng.uniform(-0.105, 0.105, 16000) + rng.normal(0.0, sigma, 16000)  # both faces unseen
        seen = seen_face(rng, 0.03, sigma, n_face=3200, n_plateau=12800)  # another axis, a seen face
        (lower, upper), _ = fit_faces(np.stack([edges_only, seen], axis=1))[0]
        errors += [upper.position - 0.105, -0.105 - lower.position]
    # an edge carries less than a face: within a fifth of sigma on average, 1 mm at worst
    assert abs(np.mean(errors)) < max(1.5e-4, 0.2 * sigma)
    assert np.max(np.abs(errors)) < 1e-3


def test_the_clouds_noise_holds_a_lone_edge_in_place():
    # A lone edge's fit can trade a shifted edge for a broad spike (seed 2, draw 6, lower face);
    # held to the noise of the seen face it stays within 0.75 sigma.
    rng = np.random.default_rng(2)
    for _ in range(6):
        edge = rng.uniform(-0.105, 0.105, 16000) + rng.normal(0.0, 0.002, 16000)
    alone = fit_face_pair(edge)[0].position
    seen = seen_face(rng, 0.03, 0.002, n_face=3200, n_plateau=12800)
    (joint, _), _ = fit_faces(np.stack([edge, seen], axis=1))[0]
    assert abs(joint.position + 0.105) < 1.5e-3
    assert abs(joint.position + 0.105) <= abs(alone + 0.105) + 1e-9


def test_the_fitted_noise_is_the_noise():
    rng = np.random.default_rng(3)
    for sigma in (0.0004, 0.001, 0.002):
        assert fit_face_pair(seen_face(rng, 0.0, sigma))[1].sigma == pytest.approx(sigma, rel=0.3)


def test_the_estimate_does_not_grow_with_the_point_count():
    rng = np.random.default_rng(4)
    fits = [fit_face_pair(seen_face(rng, 0.02, 0.001, n_face=n // 5, n_plateau=4 * n // 5))[1] for n in (2000, 200000)]
    assert abs(fits[0].position - fits[1].position) < 5e-4
    assert abs(fits[1].position - 0.02) < 1e-4


def test_a_coarser_scale_is_the_same_fit_on_scaled_data():
    rng = np.random.default_rng(5)
    x = seen_face(rng, 0.03, 0.002, n_face=600, n_plateau=1800)
    scaled = fit_face_pair(x, scale=2.0)[1]
    direct = fit_face_pair(x / 2.0)[1]
    assert scaled.position == pytest.approx(2.0 * direct.position, abs=1e-12)
    assert scaled.sigma == pytest.approx(2.0 * direct.sigma, abs=1e-12)


def test_too_few_points_return_the_robust_extreme():
    x = np.linspace(0.0, 0.1, 20)
    lower, upper = fit_face_pair(x)
    assert np.isnan(upper.sigma) and np.isnan(lower.sigma)
    assert 0.09 < upper.position <= 0.1 and 0.0 <= lower.position < 0.01


def test_fit_scale_is_one_for_dense_clouds_and_grows_with_spacing():
    assert fit_scale(0.001) == 1.0
    assert fit_scale(0.005) == pytest.approx(2.0)
    assert FACE_IN > 0


def test_window_histograms_match_numpys_bincount_of_each_window():
    from screwmetric.geometry.edge_profiles import BIN
    from screwmetric.geometry.edges import _window_histograms

    rng = np.random.default_rng(5)
    values = rng.normal(0.0, 0.03, 5000)
    top, bottom, n_bins = 0.05, -0.04, 40
    upper, lower, n_upper, n_lower = _window_histograms(values, top - 0.014, -bottom - 0.014, BIN, n_bins)
    windows = ((values, top - 0.014, upper, n_upper), (-values, -bottom - 0.014, lower, n_lower))
    for window, start, hist, size in windows:
        inside = window[window >= start]
        bins = ((inside - start) / BIN).astype(np.int64)
        assert size == inside.shape[0]
        np.testing.assert_array_equal(hist, np.bincount(bins[bins < n_bins], minlength=n_bins))


def test_density_profile_is_numpys_bincount_from_the_lowest_value():
    from screwmetric.geometry.edges import ANCHOR_BIN, _density_profile

    values = np.random.default_rng(6).uniform(-0.1, 0.07, 3000)
    lo, counts = _density_profile(values, ANCHOR_BIN)
    assert lo == values.min()
    np.testing.assert_array_equal(counts, np.bincount(((values - values.min()) / ANCHOR_BIN).astype(np.int64)))


def numpy_extremes(proj):
    """The robust extremes written with numpy (the compiled kernel's oracle): quantiles of a strided
    sample, pulled in to where the density profile of 2 mm bins falls below a quarter of the
    lower-quartile point's bin."""
    from screwmetric.geometry.edges import ANCHOR_BIN, ANCHOR_FRACTION, EXTREME_QUANTILE, QUANTILE_SAMPLE

    sample = np.sort(proj[:: max(1, proj.shape[0] // QUANTILE_SAMPLE)])
    n = sample.shape[0]
    k_lo = min(n - 1, int(np.ceil(EXTREME_QUANTILE * (n - 1))))
    k_hi = max(k_lo, int(np.floor((1.0 - EXTREME_QUANTILE) * (n - 1))))
    bottom, top = float(sample[k_lo]), float(sample[k_hi])
    counts = np.bincount(((proj - proj.min()) / ANCHOR_BIN).astype(np.int64))
    ordered = np.sort(counts)
    level = float(ordered[int(np.searchsorted(np.cumsum(ordered), 0.25 * ordered.sum()))])
    dense = np.flatnonzero(counts >= ANCHOR_FRACTION * level)
    top = min(top, proj.min() + (dense[-1] + 1) * ANCHOR_BIN)
    bottom = max(bottom, proj.min() + dense[0] * ANCHOR_BIN)
    return bottom, top


def test_the_robust_extremes_are_numpys():
    from screwmetric.geometry.edges import _extremes

    rng = np.random.default_rng(8)
    for trial in range(200):
        n = int(rng.integers(1, 25000))
        proj = rng.normal(0.0, rng.uniform(0.002, 0.08), n)
        if trial % 2:  # a fan of strays on one side, as a thin object's flying pixels
            proj = np.concatenate([proj, rng.uniform(0.0, 0.5, int(rng.integers(0, n // 4 + 1)))])
        if trial % 5 == 0:  # ties
            proj = np.round(proj, 3)
        assert _extremes(proj) == numpy_extremes(proj)


def test_the_best_candidate_is_numpys_argmin_over_the_allowed_noise_levels():
    from screwmetric.geometry.edges import SIGMAS, _best_candidate

    rng = np.random.default_rng(9)
    for trial in range(300):
        score = rng.normal(size=(6, 5, SIGMAS.shape[0]))
        if trial % 3 == 0:  # infeasible candidates, ties, and now and then a NaN
            score[rng.random(score.shape) < 0.4] = np.inf
            score[rng.random(score.shape) < 0.2] = score.flat[0]
        if trial % 10 == 0:
            score[rng.random(score.shape) < 0.02] = np.nan
        if trial % 25 == 0:
            score[:] = np.inf
        lo, hi = sorted(rng.choice(np.concatenate([SIGMAS, [0.0, 0.01]]), 2))
        allowed = (lo <= SIGMAS) & (hi >= SIGMAS)
        masked = np.where(allowed, score, np.inf) if allowed.any() else score
        expected = np.unravel_index(int(np.argmin(masked)), masked.shape)
        k, i, j, finite = _best_candidate(score, SIGMAS, lo, hi)
        assert finite == bool(np.isfinite(masked[expected]))
        if finite:  # the index matters only for a finite winner (else the fit falls back)
            assert (k, i, j) == expected


def test_each_subsets_fit_is_the_least_squares_solution_on_its_columns():
    """The written-out 2 x 2 solves against numpy's lstsq on the design's columns, candidate by candidate."""
    from screwmetric.geometry.edge_profiles import SUBSET_COLUMNS, SUBSETS, design_by_bin, fit_design, solve_subsets

    _, design, solvers = fit_design()
    n_h, n_s, n_bins, n_c = design.shape
    # a body's counts, and counts rising outwards (no face ends there: some fits go negative)
    hist = np.stack([np.random.default_rng(7).poisson(30.0, n_bins), np.linspace(0.0, 60.0, n_bins)]).astype(float)
    rhs = (hist @ design_by_bin()).reshape(2, n_h, n_s, n_c)
    variance, penalty = np.array([2.0, 3.0]), np.arange(len(SUBSETS), dtype=float)
    score, spike, plateau = solve_subsets(solvers, rhs, np.sum(hist * hist, axis=1), variance, penalty, SUBSET_COLUMNS)
    rng = np.random.default_rng(8)
    picks = [(w, k, int(rng.integers(n_h)), int(rng.integers(n_s))) for w in (0, 1) for k in range(len(SUBSETS))]
    assert np.isinf([score[p] for p in picks]).any() and np.isfinite([score[p] for p in picks]).any()
    for w, k, h, s in picks:
        columns = list(SUBSETS[k])
        a = design[h, s][:, columns]
        coef, *_ = np.linalg.lstsq(a, hist[w], rcond=None)
        sse = float(np.sum((hist[w] - a @ coef) ** 2))
        expected = sse / variance[w] + penalty[k] if np.all(coef >= 0.0) else np.inf
        np.testing.assert_allclose(score[w, k, h, s], expected, rtol=1e-6, atol=1e-6)
        by_column = dict(zip(columns, coef, strict=True))
        np.testing.assert_allclose(spike[w, k, h, s], by_column.get(0, 0.0), rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(plateau[w, k, h, s], by_column.get(1, 0.0), rtol=1e-6, atol=1e-9)
