"""The finger closing's batched passes against the numpy forms they replaced, and against geometry worked by hand."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from screwmetric.compiled import columns
from screwmetric.geometry.se3 import invert, transform_points
from service.planner.contacts import MIN_POINTS, OUTER_FRACTION, OUTER_SKIP, outer_surface
from service.planner.finger_closing import _close_sides, _group_hits, surface_normals
from service.planner.gripper import PANDA, hand_bounds, hand_boxes, points_in_hand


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


def _numpy_side(outward, band):
    """The outer-layer rule as whole-array numpy: surface, layer mask, 3rd outermost point."""
    ordered = np.sort(outward)[::-1]  # outermost first
    n = ordered.shape[0]
    anchor = ordered[min(n - 1, max(OUTER_SKIP, int(np.floor(OUTER_FRACTION * (n - 1)))))]
    layer = outward >= anchor - band
    third = float(ordered[MIN_POINTS - 1]) if ordered.shape[0] >= MIN_POINTS else np.nan
    return float(np.median(outward[layer])), layer, third


def test_the_outer_surface_is_the_median_of_the_outer_layer(rng):
    for n in (1, 2, 3, 7, 10, 11, 64, 501):
        outward = rng.normal(0.0, 0.004, n)
        outward[: n // 3] += 0.01  # a second face deeper in: outside the layer
        expected, layer, _ = _numpy_side(outward, 0.003)
        surface, floor = outer_surface(np.sort(outward), 0.003)
        assert surface == pytest.approx(expected, abs=1e-15)
        assert np.array_equal(outward >= floor, layer)


def test_the_batched_closing_finds_what_numpy_finds_for_every_candidate(rng):
    cloud = rng.normal(0.0, 0.05, (5000, 3))
    g, band = PANDA, 0.003
    poses = np.stack([_random_pose(rng) for _ in range(30)])
    halves = 0.5 * rng.uniform(0.03, 0.08, poses.shape[0])
    between, contacts, anchors = _close_sides(
        *columns(cloud),
        np.ascontiguousarray(poses[:, :3, :3]),
        np.ascontiguousarray(poses[:, :3, 3]),
        0.5 * g.finger_width,
        -g.finger_depth,
        g.finger_tip,
        halves,
        band,
    )
    for k, T in enumerate(poses):
        local = transform_points(invert(T), cloud)
        keep = (np.abs(local[:, 0]) <= 0.5 * g.finger_width) & (local[:, 2] >= -g.finger_depth)
        keep &= (local[:, 2] <= g.finger_tip) & (np.abs(local[:, 1]) < halves[k])
        assert between[k] == keep.sum()
        if keep.sum() < MIN_POINTS:
            assert np.isnan(contacts[k]).all() and np.isnan(anchors[k]).all()
            continue
        inside = local[keep]
        for side, sign in ((0, -1.0), (1, 1.0)):
            surface, layer, third = _numpy_side(sign * inside[:, 1], band)
            expected = [inside[layer, 0].mean(), sign * surface, inside[layer, 2].mean()]
            np.testing.assert_allclose(contacts[k, side], expected, atol=1e-12)
            assert anchors[k, side] == pytest.approx(third, abs=1e-12)
    assert (between >= MIN_POINTS).sum() >= 10  # the draw tests the layers, not only empty hands


def test_the_batched_hits_count_what_numpy_counts(rng):
    cloud = rng.normal(0.0, 0.05, (5000, 3))
    poses = np.stack([_random_pose(rng) for _ in range(20)])
    openings = rng.uniform(0.03, 0.08, poses.shape[0])
    lo, hi = hand_bounds(PANDA, openings)
    # group 0: the left finger alone; group 1: the whole hand grown by 2 mm
    box_lo = np.concatenate([lo[:, 1:2], lo - 0.002], axis=1)
    box_hi = np.concatenate([hi[:, 1:2], hi + 0.002], axis=1)
    got = _group_hits(
        *columns(cloud),
        np.ascontiguousarray(poses[:, :3, :3]),
        np.ascontiguousarray(poses[:, :3, 3]),
        box_lo,
        box_hi,
        np.array([0, 1, 1, 1], dtype=np.int64),
        2,
    )
    for k, T in enumerate(poses):
        local = transform_points(invert(T), cloud)
        hand = hand_boxes(PANDA, float(openings[k]))
        expected = [
            int(points_in_hand(local, hand[1:2]).sum()),
            int(points_in_hand(local, hand, 0.002).sum()),  # a point in the palm and a finger counts once
        ]
        assert got[k].tolist() == expected
    assert got[:, 1].sum() > 0


def test_the_hand_boxes_are_the_panda_datasheet_boxes_at_any_opening():
    lo, hi = hand_bounds(PANDA, np.array([0.0, 0.05]))
    # fingers 22 mm wide, 13 mm thick, from the palm's face to 9 mm past the TCP; the face is the
    # housing's lowest (0.066 m from the flange) and 1.4 mm of margin: 0.1034 - 0.0674 = 0.036 m
    # behind the TCP (not the finger joints' 0.0584 m, inside the housing)
    np.testing.assert_allclose(lo[1, 1], [-0.011, 0.025, -0.036], atol=1e-15)
    np.testing.assert_allclose(hi[1, 1], [0.011, 0.038, 0.009], atol=1e-15)
    np.testing.assert_allclose(lo[1, 2], [-0.011, -0.038, -0.036], atol=1e-15)
    np.testing.assert_allclose(hi[1, 2], [0.011, -0.025, 0.009], atol=1e-15)
    np.testing.assert_allclose(lo[0, 0], [-0.0325, -0.105, -0.1034], atol=1e-15)  # the palm, up to the flange
    np.testing.assert_allclose(hi[0, 0], [0.0325, 0.105, -0.036], atol=1e-15)
    closed = hand_boxes(PANDA, 0.0)
    assert closed[1].lo[1] == 0.0 and closed[2].hi[1] == 0.0


def test_the_normals_of_a_tilted_plane_are_its_normal(rng):
    # a plane through the origin, normal n, sampled densely, with a second plane 2 cm behind it
    n = np.array([0.3, -0.2, 0.9])
    n /= np.linalg.norm(n)
    u = np.cross(n, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    s, t = rng.uniform(-0.05, 0.05, (2, 4000))
    plane = s[:, None] * u + t[:, None] * v
    points = np.concatenate([plane, plane - 0.02 * n])
    at = plane[:6]
    inward = np.tile(-n, (6, 1))  # a pad pressing on the plane from its n side
    inward[3:] = -inward[3:]  # the other pads face the other way: the normal follows the pad
    inward[5] = [-0.3, 0.2, 0.0]  # a tilted pad: still the plane's normal, turned towards it
    inward[5] /= np.linalg.norm(inward[5])
    far = np.array([[0.5, 0.5, 0.5]])  # nothing within the radius: the pad's own normal
    got = surface_normals(
        cKDTree(points), points, np.concatenate([at, far]), np.concatenate([inward, [[0.0, 0.0, 1.0]]]), 0.004
    )
    for k in range(6):
        expected = n if n @ inward[k] > 0 else -n
        np.testing.assert_allclose(got[k], expected, atol=1e-3)  # the plane's points only (the band)
    np.testing.assert_allclose(got[6], [0.0, 0.0, 1.0])
