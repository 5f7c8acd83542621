"""The task-agnostic antipodal sampler, checked on synthetic clouds whose surface normals are known."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim_harness.antipodal import FRICTION, PREGRASP_DISTANCE, WIDTH_TOLERANCE, AntipodalSampler, HandModel
from sim_harness.panda import MAX_OPENING, OPENING_CLEARANCE

CONE = math.atan(FRICTION)
#: A can like the soda can: radius and height, metres, its axis through (0.55, 0.02).
RADIUS, HEIGHT, AXIS_XY = 0.033, 0.12, np.array([0.55, 0.02])
#: A box like the sugar box turned 0.3 rad: centre, extents (x, y, z), yaw.
BOX_CENTRE, BOX_EXTENTS, BOX_YAW = np.array([0.55, -0.03, 0.05]), np.array([0.09, 0.045, 0.1]), 0.3


def _cylinder(rng: np.random.Generator, noise: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """A partial can (280 degrees of its side seen, facing the robot, and its top): points and true normals."""
    angle = np.pi + rng.uniform(-np.radians(140), np.radians(140), 2500)
    z = rng.uniform(0.0, HEIGHT, angle.size)
    radial = np.stack([np.cos(angle), np.sin(angle), np.zeros_like(angle)], axis=1)
    side = np.column_stack([AXIS_XY + RADIUS * radial[:, :2], z])
    r = RADIUS * np.sqrt(rng.uniform(0.0, 1.0, 400))
    phi = rng.uniform(0.0, 2 * np.pi, r.size)
    top = np.column_stack([AXIS_XY[0] + r * np.cos(phi), AXIS_XY[1] + r * np.sin(phi), np.full(r.size, HEIGHT)])
    points = np.concatenate([side, top]) + rng.normal(0.0, noise, (angle.size + r.size, 3))
    return points, np.concatenate([radial, np.tile([0.0, 0.0, 1.0], (r.size, 1))])


def _cylinder_normal(point: np.ndarray) -> np.ndarray:
    """The can's true outward normal at the surface point nearest ``point``."""
    if point[2] > HEIGHT - 0.002:
        return np.array([0.0, 0.0, 1.0])
    radial = np.append(point[:2] - AXIS_XY, 0.0)
    return np.asarray(radial / np.linalg.norm(radial), dtype=np.float64)


def _box_rotation() -> np.ndarray:
    c, s = math.cos(BOX_YAW), math.sin(BOX_YAW)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _box(rng: np.random.Generator) -> np.ndarray:
    """A partial box: its top and three sides, the +x side (facing away from the robot) unseen."""
    half = BOX_EXTENTS / 2
    faces = []
    for axis, sign in ((0, -1), (1, 1), (1, -1), (2, 1)):
        local = rng.uniform(-half, half, (1500, 3))
        local[:, axis] = sign * half[axis]
        faces.append(local)
    return np.asarray(np.concatenate(faces) @ _box_rotation().T + BOX_CENTRE, dtype=np.float64)


def _box_normal(point: np.ndarray) -> np.ndarray:
    """The box's true outward normal at ``point`` (on its surface): the face it lies on."""
    local = _box_rotation().T @ (point - BOX_CENTRE)
    axis = int(np.argmin(BOX_EXTENTS / 2 - np.abs(local)))
    normal = np.zeros(3)
    normal[axis] = np.sign(local[axis])
    return _box_rotation() @ normal


def _assert_antipodal(grasps, true_normal) -> None:
    """Every grasp's closing axis (TCP y) lies within the friction cone of both contacts' true normals."""
    for T, contacts in zip(grasps.T_base_tcp, grasps.contacts, strict=True):
        closing = T[:3, 1]
        for contact in contacts:
            cos = abs(float(closing @ true_normal(contact)))
            assert math.degrees(math.acos(min(cos, 1.0))) <= math.degrees(CONE), (contact, closing)


def test_every_grasp_on_a_can_closes_across_its_diameter_within_the_friction_cone():
    grasps = AntipodalSampler().sample(_cylinder(np.random.default_rng(1))[0], rng=0)
    assert len(grasps) >= 20
    _assert_antipodal(grasps, _cylinder_normal)
    np.testing.assert_allclose(grasps.widths, 2 * RADIUS, atol=0.003)
    # the contacts straddle the axis: their midpoint is on it, within a few millimetres
    mid = grasps.contacts.mean(axis=1)
    assert np.max(np.linalg.norm(mid[:, :2] - AXIS_XY, axis=1)) < 0.004


def test_a_noisy_can_with_outliers_and_table_bleed_still_gives_antipodal_grasps_of_its_diameter():
    rng = np.random.default_rng(2)
    points, _ = _cylinder(rng, noise=0.001)
    flying = rng.uniform([0.45, -0.1, 0.0], [0.65, 0.1, 0.2], (60, 3))  # far off the surface
    bleed_angle = rng.uniform(0.0, 2 * np.pi, 200)  # the table beside the can, as a mask grown 3 px sees it
    ring = RADIUS + rng.uniform(0.0, 0.006, 200)
    bleed = np.column_stack(
        [AXIS_XY[0] + ring * np.cos(bleed_angle), AXIS_XY[1] + ring * np.sin(bleed_angle), rng.normal(0.0, 5e-4, 200)]
    )
    grasps = AntipodalSampler().sample(np.concatenate([points, flying, bleed]), rng=0)
    assert len(grasps) >= 10
    _assert_antipodal(grasps, _cylinder_normal)
    np.testing.assert_allclose(grasps.widths, 2 * RADIUS, atol=0.005)


def test_every_grasp_on_a_box_closes_across_its_seen_pair_of_faces():
    grasps = AntipodalSampler().sample(_box(np.random.default_rng(3)), rng=0)
    assert len(grasps) >= 20
    _assert_antipodal(grasps, _box_normal)
    # only the 45 mm pair is seen on both sides: every width is that side, every closing axis its normal
    np.testing.assert_allclose(grasps.widths, BOX_EXTENTS[1], atol=0.003)
    across = np.abs(grasps.T_base_tcp[:, :3, 1] @ (_box_rotation() @ np.array([0.0, 1.0, 0.0])))
    assert np.all(across >= math.cos(CONE))


@pytest.mark.parametrize("cloud", ["cylinder", "box"])
def test_no_grasp_comes_from_below_and_the_hand_stays_above_the_table(cloud):
    rng = np.random.default_rng(4)
    points = _cylinder(rng)[0] if cloud == "cylinder" else _box(rng)
    grasps = AntipodalSampler().sample(points, rng=0)
    T = grasps.T_base_tcp
    approach = T[:, :3, 2]
    assert np.all(approach[:, 2] <= 1e-9)
    tips = T[:, :3, 3] + HandModel().finger_tip * approach
    assert np.all(tips[:, 2] > 0.0) and np.all(T[:, 2, 3] > 0.0)
    # some come from above, some from the side
    assert np.any(approach[:, 2] < -0.9) and np.any(np.abs(approach[:, 2]) < 0.1)


def test_poses_follow_our_tcp_convention_with_their_pregrasps_and_openings():
    grasps = AntipodalSampler().sample(_cylinder(np.random.default_rng(5))[0], rng=0)
    T, pre = grasps.T_base_tcp, grasps.T_base_pregrasp
    R = T[:, :3, :3]
    np.testing.assert_allclose(R @ np.transpose(R, (0, 2, 1)), np.tile(np.eye(3), (len(T), 1, 1)), atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-9)
    np.testing.assert_allclose(np.cross(R[:, :, 1], R[:, :, 2]), R[:, :, 0], atol=1e-9)  # x = y x z
    np.testing.assert_allclose(pre[:, :3, :3], R)
    np.testing.assert_allclose(pre[:, :3, 3], T[:, :3, 3] - PREGRASP_DISTANCE * R[:, :, 2], atol=1e-12)
    # the fingers open past everything between them: the pair's width plus the clearance, a little more
    # where the cloud between the fingers is wider than the pair, never past the hand's opening
    assert np.all(grasps.openings >= np.minimum(grasps.widths + OPENING_CLEARANCE, MAX_OPENING) - 1e-12)
    assert np.all(grasps.openings <= np.minimum(grasps.widths + OPENING_CLEARANCE + WIDTH_TOLERANCE, MAX_OPENING))
    assert np.all(np.diff(grasps.quality) <= 1e-12)  # best first
    # each grasp is followed by its twin, turned 180 degrees about the approach
    np.testing.assert_allclose(T[1::2, :3, 1], -T[0::2, :3, 1], atol=1e-12)
    np.testing.assert_allclose(T[1::2, :3, 2], T[0::2, :3, 2], atol=1e-12)


def test_the_same_seed_gives_the_same_grasps_and_another_seed_others():
    points = _box(np.random.default_rng(6))
    sampler = AntipodalSampler(seeds=150)
    a, b = sampler.sample(points, rng=7), sampler.sample(points, rng=np.random.default_rng(7))
    np.testing.assert_array_equal(a.T_base_tcp, b.T_base_tcp)
    np.testing.assert_array_equal(a.widths, b.widths)
    c = sampler.sample(points, rng=8)
    assert a.T_base_tcp.shape != c.T_base_tcp.shape or not np.allclose(a.T_base_tcp, c.T_base_tcp)


def test_a_cloud_too_wide_for_the_hand_or_too_small_gives_no_grasp():
    rng = np.random.default_rng(9)
    wide = _box(rng) * np.array([1.0, 3.0, 1.0])  # the seen pair 135 mm apart
    assert len(AntipodalSampler().sample(wide, rng=0)) == 0
    few = AntipodalSampler().sample(_box(rng)[:10], rng=0)
    assert len(few) == 0 and few.T_base_tcp.shape == (0, 4, 4) and few.contacts.shape == (0, 2, 3)
