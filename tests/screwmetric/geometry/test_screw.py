import numpy as np
import pytest

from screwmetric.errors import InvalidScrewError, InvalidTransformError, ScrewGraspError
from screwmetric.geometry.screw import (
    distance_point_to_screw,
    screw_from_axis_point,
    screw_from_plucker,
    screw_motion,
    screw_to_axis_point,
    transform_screw,
)
from screwmetric.geometry.se3 import make_transform, rotation_from_quaternion


def test_axis_point_worked_example():
    # Line along +y through (0.05, 0, -0.1): m = p x l = (0.1, 0, 0.05).
    s = screw_from_axis_point([0, 1, 0], [0.05, 0.0, -0.1])
    np.testing.assert_allclose(s.l, [0, 1, 0])
    np.testing.assert_allclose(s.m, [0.1, 0.0, 0.05])
    np.testing.assert_allclose(s.point(), [0.05, 0.0, -0.1])  # the closest point to the origin


def test_axis_point_round_trip(rng):
    for _ in range(50):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        point = rng.uniform(-1, 1, 3)
        s = screw_from_axis_point(axis, point)
        axis2, foot = screw_to_axis_point(s)
        np.testing.assert_allclose(axis2, axis, atol=1e-12)
        assert distance_point_to_screw(point, s) < 1e-12
        assert distance_point_to_screw(foot, s) < 1e-12
        np.testing.assert_allclose(foot @ axis, 0.0, atol=1e-12)  # foot is perpendicular to l
        again = screw_from_plucker(s.l, s.m)
        np.testing.assert_allclose(again.as_vector(), s.as_vector(), atol=1e-12)


def test_nearly_unit_direction_is_normalised():
    s = screw_from_plucker([0, 0, 1.0009], [0.1, 0, 0])
    np.testing.assert_allclose(np.linalg.norm(s.l), 1.0)


@pytest.mark.parametrize("l", [[0, 0, 0], [0, 0, 1.002], [0, 0, 0.5], [np.nan, 0, 1], [1, 0], "abc"])
def test_bad_direction_raises_invalid_screw(l):
    with pytest.raises(InvalidScrewError) as info:
        screw_from_plucker(l, [0, 0, 0])
    assert info.value.code == "invalid_screw"
    assert info.value.field == "l"
    assert isinstance(info.value, ScrewGraspError)


def test_moment_not_orthogonal_raises():
    with pytest.raises(InvalidScrewError) as info:
        screw_from_plucker([0, 0, 1], [0, 0, 1e-5])
    assert info.value.field == "m"
    # Within tolerance passes.
    screw_from_plucker([0, 0, 1], [0.2, 0, 5e-7])


def test_zero_axis_raises_with_axis_field():
    with pytest.raises(InvalidScrewError) as info:
        screw_from_axis_point([0, 0, 0], [0, 0, 0])
    assert info.value.field == "axis"


def test_transform_screw_matches_transforming_the_points(rng):
    for _ in range(20):
        q = rng.normal(size=4)
        t = make_transform(rotation_from_quaternion(q / np.linalg.norm(q)), rng.uniform(-1, 1, 3))
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        p0 = rng.uniform(-1, 1, 3)
        s_b = screw_from_axis_point(axis, p0)
        s_a = transform_screw(t, s_b)
        expected = screw_from_axis_point(t[:3, :3] @ axis, t[:3, :3] @ p0 + t[:3, 3])
        np.testing.assert_allclose(s_a.as_vector(), expected.as_vector(), atol=1e-12)
        assert abs(s_a.l @ s_a.m) < 1e-12


def test_transform_screw_worked_example():
    # Rotate 90 degrees about z and shift by (1, 0, 0): the z axis through the origin becomes the
    # vertical line through (1, 0, 0), whose moment is (1, 0, 0) x (0, 0, 1) = (0, -1, 0).
    t = make_transform([[0, -1, 0], [1, 0, 0], [0, 0, 1]], [1, 0, 0])
    s = transform_screw(t, screw_from_axis_point([0, 0, 1], [0, 0, 0]))
    np.testing.assert_allclose(s.l, [0, 0, 1])
    np.testing.assert_allclose(s.m, [0, -1, 0])


def test_transform_screw_bad_shape():
    with pytest.raises(InvalidTransformError):
        transform_screw(np.eye(3), screw_from_axis_point([0, 0, 1], [0, 0, 0]))


def test_a_reversed_screw_is_the_same_line_the_other_way():
    screw = screw_from_axis_point([0.0, 0.6, 0.8], [0.1, -0.2, 0.3])
    back = screw.reversed()
    np.testing.assert_allclose(back.l, [0.0, -0.6, -0.8])
    np.testing.assert_allclose(back.point(), screw.point(), atol=1e-15)  # the same line
    # turning -theta about the reversed line is turning +theta about the line
    np.testing.assert_allclose(screw_motion(back, -0.7), screw_motion(screw, 0.7), atol=1e-12)
