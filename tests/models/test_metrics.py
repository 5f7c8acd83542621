import numpy as np
import pytest
from scipy import stats

from models.metrics import group_metrics, rankdata, spearman, top_k_fraction


def test_rankdata_and_spearman_match_scipy(rng):
    for _ in range(20):
        a = rng.integers(0, 5, 30).astype(float)  # with ties
        b = rng.normal(size=30)
        np.testing.assert_allclose(rankdata(a), stats.rankdata(a))
        assert spearman(a, b) == pytest.approx(stats.spearmanr(a, b).statistic, abs=1e-12)


def test_spearman_extremes():
    x = np.arange(10.0)
    assert spearman(x, x**3) == pytest.approx(1.0)
    assert spearman(x, -x) == pytest.approx(-1.0)
    assert np.isnan(spearman(x, np.ones(10)))


def test_top_k_fraction():
    labels = np.array([0.0, 0.2, 1.0, 0.5, 0.9])
    assert top_k_fraction(labels, labels, k=1) == 1.0
    assert top_k_fraction(labels, -labels, k=2) == pytest.approx(0.2)
    assert top_k_fraction(labels, np.array([0, 0, 0, 1.0, 2.0]), k=2) == pytest.approx(0.9)


def test_group_metrics_medians():
    groups = np.array([0] * 5 + [1] * 5)
    labels = np.tile(np.linspace(0, 1, 5), 2)
    scores = np.concatenate([labels[:5], -labels[5:]])
    gm = group_metrics(groups, labels, scores)
    assert gm.groups == 2
    np.testing.assert_allclose(gm.spearman, [1.0, -1.0])
    assert gm.spearman_median == pytest.approx(0.0)
