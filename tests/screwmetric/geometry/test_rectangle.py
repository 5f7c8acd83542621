"""The footprint's yaw search: its compiled order statistics against a sort, and the yaw it finds."""

import numpy as np
import pytest

from screwmetric.geometry.rectangle import YAW_TRIM, _trimmed_areas, robust_footprint_axes


def _areas_by_sorting(points_2d, angles):
    n = points_2d.shape[0]
    lo, hi = int(YAW_TRIM * (n - 1)), int(np.ceil((1.0 - YAW_TRIM) * (n - 1)))
    areas = []
    for a in angles:
        c, s = np.cos(a), np.sin(a)
        u = np.sort(points_2d[:, 0] * c + points_2d[:, 1] * s)
        v = np.sort(points_2d[:, 1] * c - points_2d[:, 0] * s)
        areas.append((u[hi] - u[lo]) * (v[hi] - v[lo]))
    return np.array(areas)


@pytest.mark.parametrize("n", [3, 10, 51, 510])
def test_trimmed_areas_are_the_sorted_projections_order_statistics(n):
    rng = np.random.default_rng(n)
    points = rng.normal(0.0, [0.08, 0.03], (n, 2))
    points[: max(1, n // 20)] *= 3.0  # a few strays
    points[-1] = points[0]  # a tie
    angles = np.radians(np.arange(0.0, 90.0, 3.0))
    np.testing.assert_array_equal(_trimmed_areas(points, angles), _areas_by_sorting(points, angles))


def test_yaw_of_a_turned_rectangle_with_strays_at_a_corner():
    rng = np.random.default_rng(2)
    yaw = np.radians(25.0)
    body = rng.uniform([-0.08, -0.03], [0.08, 0.03], (2000, 2))
    strays = np.array([0.12, 0.06]) + rng.normal(0.0, 0.002, (15, 2))  # flying pixels off one corner
    rot = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    axes = robust_footprint_axes(np.vstack([body, strays]) @ rot.T)
    found = np.degrees(np.arctan2(axes[:, 1], axes[:, 0])) % 90.0
    assert np.min(np.abs(found - 25.0)) < 0.5
