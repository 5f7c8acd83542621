import numpy as np
import pytest

from models.metrics import group_metrics, spearman, top_k_fraction


def test_spearman_hand_worked_with_ties():
    # a = [1, 2, 2, 3] ranks [1, 2.5, 2.5, 4] (the tie takes the average rank), b ranks [1, 3, 2, 4];
    # deviations from the mean rank 2.5: [-1.5, 0, 0, 1.5] and [-1.5, 0.5, -0.5, 1.5], so
    # rho = 4.5 / sqrt(4.5 * 5) = 3 / sqrt(10).
    assert spearman([1, 2, 2, 3], [10, 30, 20, 40]) == pytest.approx(3 / np.sqrt(10), abs=1e-12)
    # Ties on both sides: a ranks [1.5, 1.5, 3, 4], b ranks [1, 2.5, 2.5, 4]; deviations
    # [-1, -1, 0.5, 1.5] and [-1.5, 0, 0, 1.5]: rho = 3.75 / sqrt(4.5 * 4.5) = 5 / 6.
    assert spearman([0, 0, 1, 2], [5, 7, 7, 9]) == pytest.approx(5 / 6, abs=1e-12)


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
