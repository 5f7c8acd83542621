"""The finger closing's compiled passes against the numpy forms they replaced (transform, masks, hand boxes)."""

import numpy as np

from screwmetric.compiled import columns
from screwmetric.geometry.se3 import invert, transform_points
from service.planner.finger_closing import _between, _hits
from service.planner.gripper import PANDA, hand_boxes, points_in_hand


def _random_pose(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    x, y, z, w = q
    rot = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = rot, rng.normal(0.0, 0.02, 3)
    return T


def test_the_compiled_passes_count_what_numpy_counts(rng):
    cloud = rng.normal(0.0, 0.05, (5000, 3))
    for _ in range(20):
        T = _random_pose(rng)
        local = transform_points(invert(T), cloud)
        half = 0.5 * rng.uniform(0.03, 0.08)
        g = PANDA
        keep = (np.abs(local[:, 0]) <= 0.5 * g.finger_width) & (local[:, 2] >= -g.finger_depth)
        keep &= (local[:, 2] <= g.finger_tip) & (np.abs(local[:, 1]) < half)
        got = _between(
            *columns(cloud),
            T[:3, :3].copy(),
            T[:3, 3].copy(),
            0.5 * g.finger_width,
            -g.finger_depth,
            g.finger_tip,
            half,
        )
        np.testing.assert_allclose(got, local[keep], atol=1e-12)
        hand = hand_boxes(g, 2 * half)
        expected = [
            int(points_in_hand(local, hand[1:2]).sum()),
            int(points_in_hand(local, hand, 0.002).sum()),  # a point in the palm and a finger counts once
        ]
        assert _hits(columns(cloud), T, [(hand[1:2], 0.0), (hand, 0.002)]) == expected
