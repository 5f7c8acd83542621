"""Screw motions and straight Cartesian paths, against rotations worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.screw import rodrigues
from screwmetric.geometry.se3 import invert, validate_transform
from sim_harness.motion import interpolate_poses, line_poses, rotation_angle, screw_motion_poses
from tests.sim_harness.conftest import DOWN, tcp


def turn(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' formula written out: ``I + sin(t) K + (1 - cos(t)) K^2`` for the unit axis's K."""
    x, y, z = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def test_rodrigues_is_the_turn_about_the_axis() -> None:
    # A quarter turn about z takes x to y; about (1, 1, 1) a third of a turn cycles the axes.
    assert np.allclose(rodrigues([0, 0, 2], np.pi / 2), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)
    assert np.allclose(rodrigues([1, 1, 1], 2 * np.pi / 3), [[0, 0, 1], [1, 0, 0], [0, 1, 0]], atol=1e-15)
    rng = np.random.default_rng(7)
    for _ in range(50):
        axis, angle = rng.normal(size=3), rng.uniform(-2 * np.pi, 2 * np.pi)
        np.testing.assert_allclose(rodrigues(axis, angle), turn(axis, angle), rtol=0, atol=1e-12)
    with pytest.raises(InvalidInputError, match="axis"):
        rodrigues([0, 0, 0], 1.0)


def test_screw_motion_poses() -> None:
    T0 = tcp([0.5, 0.1, 0.3], DOWN @ rodrigues([0, 0, 1], 0.3))
    axis, point, angle = np.array([0.0, 0.6, 0.8]), np.array([0.55, 0.0, 0.1]), np.radians(70)
    poses = screw_motion_poses(T0, axis, point, angle, steps=10)
    assert len(poses) == 11 and np.allclose(poses[0], T0)
    for T in poses:
        validate_transform(T)
    R = rodrigues(axis, angle)
    assert np.allclose(poses[-1][:3, :3], R @ T0[:3, :3])
    assert np.allclose(poses[-1][:3, 3], R @ (T0[:3, 3] - point) + point)
    # Points on the axis stay fixed; the angle grows linearly.
    moved = poses[5] @ invert(T0)
    assert np.allclose(moved[:3, :3] @ (point + 0.3 * axis) + moved[:3, 3], point + 0.3 * axis)
    assert rotation_angle(T0[:3, :3], poses[5][:3, :3]) == pytest.approx(angle / 2)
    # Pitch: translation along the axis of pitch * angle.
    pitched = screw_motion_poses(T0, axis, point, angle, pitch=0.02, steps=4)
    assert np.allclose(pitched[-1][:3, 3] - poses[-1][:3, 3], 0.02 * angle * axis)
    with pytest.raises(InvalidInputError):
        screw_motion_poses(T0, [0, 0, 0], point, angle)
    with pytest.raises(InvalidInputError):
        screw_motion_poses(T0, axis, point, angle, steps=0)


def test_interpolate_poses_is_straight() -> None:
    a = tcp([0.4, -0.1, 0.3])
    b = tcp([0.6, 0.1, 0.1], DOWN @ rodrigues([0, 0, 1], 1.0))
    path = interpolate_poses(a, b, 8)
    assert np.allclose(path[0], a) and np.allclose(path[-1], b)
    assert np.allclose(path[4][:3, 3], [0.5, 0.0, 0.2])
    assert rotation_angle(a[:3, :3], path[4][:3, :3]) == pytest.approx(0.5)
    with pytest.raises(InvalidInputError, match="steps"):
        interpolate_poses(a, b, 0)


@pytest.mark.parametrize("angle", [1e-3, 0.05, 1.0, 3.0])
def test_interpolated_orientations_turn_evenly_about_one_axis(angle: float) -> None:
    """From R0 to R0 R_u(angle): the pose at fraction s has R0 R_u(s angle), to 1e-12 (slerp).

    The small angles are where a normalised linear blend of quaternions would be off by more.
    """
    R0 = turn([0.2, -0.5, 0.8], 2.1)
    u = np.array([0.6, 0.0, -0.8])
    path = interpolate_poses(tcp([0.0, 0.0, 0.0], R0), tcp([0.3, 0.0, 0.0], R0 @ turn(u, angle)), 10)
    for i, T in enumerate(path):
        np.testing.assert_allclose(T[:3, :3], R0 @ turn(u, angle * i / 10), rtol=0, atol=1e-12)
        assert T[0, 3] == pytest.approx(0.03 * i, abs=1e-15)


def test_interpolation_takes_the_shorter_way_round() -> None:
    # From a turn of -170 degrees to one of +170 degrees about z the short way is 20 degrees across +-180.
    a, b = tcp([0, 0, 0], turn([0, 0, 1], np.radians(-170))), tcp([0, 0, 0], turn([0, 0, 1], np.radians(170)))
    middle = interpolate_poses(a, b, 2)[1]
    np.testing.assert_allclose(middle[:3, :3], turn([0, 0, 1], np.pi), atol=1e-12)


def test_a_straight_move_has_a_waypoint_per_5_mm_or_3_degrees_and_ends_at_its_target():
    start, down = np.eye(4), np.eye(4)
    down[2, 3] = -0.101  # 101 mm: ceil(101 / 5) = 21 waypoints, the start left out
    poses = line_poses(start, down)
    assert len(poses) == 21 and np.allclose(poses[-1], down)
    steps = np.diff([p[2, 3] for p in [start, *poses]])
    assert np.allclose(steps, -0.101 / 21)
    spun = np.eye(4)
    spun[:3, :3] = rodrigues([0.0, 0.0, 1.0], np.radians(90.0))  # 90 degrees in place: 30 waypoints
    assert len(line_poses(start, spun)) == 30 and np.allclose(line_poses(start, spun)[-1], spun)
    assert len(line_poses(start, start)) == 2  # at least 2
    assert len(line_poses(start, down, steps=5)) == 5
