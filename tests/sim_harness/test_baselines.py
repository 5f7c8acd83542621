"""The task-agnostic baselines' pose orders, on hand-made poses whose answer is known."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from screwmetric.errors import InvalidInputError
from sim_harness.baselines import TOP_DOWN_DEPTH, baseline_order, centre_order, top_down_order

DOWN = np.array([0.0, 0.0, -1.0])
SIDE = np.array([1.0, 0.0, 0.0])


def _pose(centre, approach):
    """A pose whose finger contacts straddle ``centre`` across y (what the orders read)."""
    c = np.asarray(centre, dtype=float)
    return SimpleNamespace(
        position=c,
        approach=np.asarray(approach, dtype=float),
        contacts=np.stack([c - np.array([0, 0.03, 0]), c + np.array([0, 0.03, 0])]),
    )


def _plan(poses):
    # A 10 x 6 x 20 cm box standing at (0.5, 0, 0.1): its top at z = 0.2.
    return SimpleNamespace(
        poses=poses,
        box_center=np.array([0.5, 0.0, 0.1]),
        box_rotation=np.eye(3),
        box_extents=np.array([0.1, 0.06, 0.2]),
    )


def test_top_down_takes_the_centred_grasp_below_the_top_then_the_rest_of_the_cone_then_the_sides():
    tilted = np.array([np.sin(np.radians(20)), 0.0, -np.cos(np.radians(20))])
    poses = [
        _pose([0.5, 0.0, 0.1], SIDE),  # 0: the centre, from the side
        _pose([0.53, 0.0, 0.2 - TOP_DOWN_DEPTH], DOWN),  # 1: from above, 3 cm off the centre line
        _pose([0.5, 0.0, 0.2 - TOP_DOWN_DEPTH], tilted),  # 2: centred, 20 degrees off vertical
        _pose([0.5, 0.0, 0.19], DOWN),  # 3: centred, too shallow by 1 cm
        _pose([0.5, 0.0, 0.2 - TOP_DOWN_DEPTH], DOWN),  # 4: centred at the depth
        _pose([0.5, 0.0, 0.15], np.array([0.7071, 0.0, -0.7071])),  # 5: 45 degrees, outside the cone
    ]
    assert top_down_order(_plan(poses)) == [4, 2, 3, 1, 5, 0]


def test_centre_takes_the_nearest_the_box_centre_first():
    poses = [_pose([0.5, 0.0, 0.18], DOWN), _pose([0.5, 0.0, 0.11], SIDE), _pose([0.47, 0.0, 0.1], SIDE)]
    assert centre_order(_plan(poses)) == [1, 2, 0]
    assert baseline_order("centre", _plan(poses)) == [1, 2, 0]


def test_an_unknown_baseline_is_refused():
    with pytest.raises(InvalidInputError, match="top_down"):
        baseline_order("gpd", _plan([]))
