import numpy as np
import pytest

from screwmetric.errors import InvalidTransformError
from screwmetric.geometry.se3 import (
    compose,
    invert,
    make_transform,
    matrix_from_pose,
    pose_from_matrix,
    quaternion_from_rotation,
    rotation_from_quaternion,
    transform_points,
    validate_transform,
)


def random_transform(rng):
    q = rng.normal(size=4)
    return matrix_from_pose(rng.uniform(-2, 2, 3), q / np.linalg.norm(q))


def test_quaternion_worked_example():
    # 90 degrees about z: q = (0, 0, sin 45, cos 45).
    q = [0, 0, np.sqrt(0.5), np.sqrt(0.5)]
    np.testing.assert_allclose(rotation_from_quaternion(q), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)
    np.testing.assert_allclose(quaternion_from_rotation([[0, -1, 0], [1, 0, 0], [0, 0, 1]]), q, atol=1e-15)


def test_quaternion_round_trip_including_half_turns(rng):
    qs = [rng.normal(size=4) for _ in range(200)]
    qs += [np.array(v, float) for v in ([1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [1, 1, 0, 0])]
    for q in qs:
        q = q / np.linalg.norm(q)
        q = -q if q[3] < 0 else q
        r = rotation_from_quaternion(q)
        back = quaternion_from_rotation(r)
        assert back[3] >= 0
        # q and -q are the same rotation; at w = 0 either sign is valid.
        assert min(np.abs(back - q).max(), np.abs(back + q).max()) < 1e-12
        np.testing.assert_allclose(rotation_from_quaternion(back), r, atol=1e-12)


def test_pose_matrix_round_trip(rng):
    for _ in range(50):
        t = random_transform(rng)
        pose = pose_from_matrix(t)
        np.testing.assert_allclose(matrix_from_pose(pose.position, pose.quaternion_xyzw), t, atol=1e-12)


def test_compose_invert(rng):
    a, b = random_transform(rng), random_transform(rng)
    np.testing.assert_allclose(compose(a, invert(a)), np.eye(4), atol=1e-12)
    np.testing.assert_allclose(invert(compose(a, b)), compose(invert(b), invert(a)), atol=1e-12)
    pts = rng.uniform(-1, 1, (10, 3))
    np.testing.assert_allclose(transform_points(compose(a, b), pts), transform_points(a, transform_points(b, pts)))


def test_compose_worked_example():
    shift = make_transform(np.eye(3), [1, 2, 3])
    turn = make_transform([[0, -1, 0], [1, 0, 0], [0, 0, 1]], [0, 0, 0])
    # The point (1, 0, 0) of the innermost frame: turned to (0, 1, 0), then shifted to (1, 3, 3).
    np.testing.assert_allclose(transform_points(compose(shift, turn), [[1, 0, 0]]), [[1, 3, 3]])


@pytest.mark.parametrize(
    "matrix",
    [
        np.diag([1.0, 1.0, -1.0, 1.0]),  # reflection
        np.diag([2.0, 1.0, 1.0, 1.0]),  # scale
        np.eye(3),  # wrong shape
        np.vstack([np.eye(4)[:3], [0, 0, 1, 1]]),  # bad bottom row
    ],
)
def test_invalid_transforms_raise(matrix):
    with pytest.raises(InvalidTransformError) as info:
        validate_transform(matrix)
    assert info.value.code == "invalid_transform"


@pytest.mark.parametrize("q", [[0, 0, 0, 0], [0, 0, 0, 2], [0, 0, 1], [np.nan, 0, 0, 1]])
def test_invalid_quaternions_raise(q):
    with pytest.raises(InvalidTransformError):
        rotation_from_quaternion(q)


def test_transform_points_is_the_matrix_product_and_keeps_columns(rng):
    """``T p`` row by row (the homogeneous product as the oracle), answered in Fortran order."""
    from screwmetric.geometry.se3 import make_transform, transform_points

    rot, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    t = make_transform(rot * np.sign(np.linalg.det(rot)), rng.normal(size=3))
    pts = rng.normal(size=(200, 3))
    out = transform_points(t, pts)
    homogeneous = (t @ np.hstack([pts, np.ones((200, 1))]).T).T[:, :3]
    np.testing.assert_allclose(out, homogeneous, atol=1e-12)
    assert out.flags.f_contiguous
    np.testing.assert_allclose(transform_points(t, pts[0]), homogeneous[0], atol=1e-12)  # one point
