"""The pivot about a bottom edge of a box, against boxes worked out by hand (axis-aligned and yawed)."""

import numpy as np
import pytest

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.obb import OrientedBox
from screwmetric.geometry.pivot import EnvContact, pivot_edge, pivot_task
from screwmetric.geometry.synthetic import box_scene

#: A 0.2 x 0.1 x 0.3 m box standing on the table (z = 0) with its centre at (0.5, 0.1, 0.15).
CENTER, EXTENTS = np.array([0.5, 0.1, 0.15]), np.array([0.2, 0.1, 0.3])


@pytest.mark.parametrize(
    ("face", "mid", "axis", "ends"),
    [
        # +x face: the edge at x = 0.6 runs along y; the centre lies at -x of it, so +y lifts it:
        # y x (c - p) = (0, 1, 0) x (-0.1, 0, 0.15) = (0.15, 0, 0.1), upwards.
        (0, [0.6, 0.1, 0.0], [0, 1, 0], [[0.6, 0.05, 0.0], [0.6, 0.15, 0.0]]),
        (1, [0.4, 0.1, 0.0], [0, -1, 0], [[0.4, 0.05, 0.0], [0.4, 0.15, 0.0]]),
        # +y face: the edge at y = 0.15 runs along x; x x (0, -0.05, 0.15) = (0, -0.15, -0.05): -x lifts.
        (2, [0.5, 0.15, 0.0], [-1, 0, 0], [[0.4, 0.15, 0.0], [0.6, 0.15, 0.0]]),
        (3, [0.5, 0.05, 0.0], [1, 0, 0], [[0.4, 0.05, 0.0], [0.6, 0.05, 0.0]]),
    ],
)
def test_axis_aligned_box(face, mid, axis, ends):
    pivot = pivot_edge(OrientedBox(CENTER, np.eye(3), EXTENTS), face)
    np.testing.assert_allclose(pivot.edge_mid, mid, atol=1e-15)
    np.testing.assert_allclose(pivot.axis, axis, atol=1e-15)
    np.testing.assert_allclose(pivot.screw.l, axis, atol=1e-15)
    np.testing.assert_allclose(pivot.screw.m, np.cross(mid, axis), atol=1e-15)  # m = p x l
    np.testing.assert_allclose(pivot.env_points, ends, atol=1e-15)
    np.testing.assert_allclose(pivot.env_normals, [[0, 0, 1], [0, 0, 1]])
    assert pivot.env == tuple(EnvContact(tuple(e), (0.0, 0.0, 1.0)) for e in pivot.env_points.tolist())


def test_yawed_box():
    # Yawed by 90 degrees: a0 = +y, a1 = -x. The +a0 face's edge is at y = 0.2 and runs along a1;
    # a1 x (c - p) = (-1, 0, 0) x (0, -0.1, 0.15) = (0, 0.15, 0.1), upwards: the axis is a1 = -x.
    rot = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    pivot = pivot_edge(OrientedBox(CENTER, rot, EXTENTS), 0)
    np.testing.assert_allclose(pivot.edge_mid, [0.5, 0.2, 0.0], atol=1e-15)
    np.testing.assert_allclose(pivot.axis, [-1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(pivot.env_points, [[0.55, 0.2, 0.0], [0.45, 0.2, 0.0]], atol=1e-15)
    # Yawed by 30 degrees, the -a0 face: the edge's midpoint is 0.1 m back along a0 = (cos, sin, 0).
    c, s = np.cos(np.pi / 6), np.sin(np.pi / 6)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    pivot = pivot_edge(OrientedBox(CENTER, rot, EXTENTS), 1)
    np.testing.assert_allclose(pivot.edge_mid, [0.5 - 0.1 * c, 0.1 - 0.1 * s, 0.0], atol=1e-15)
    np.testing.assert_allclose(pivot.axis, [s, -c, 0.0], atol=1e-15)  # -a1: the centre lies at +a0
    np.testing.assert_allclose(np.linalg.norm(np.diff(pivot.env_points, axis=0)), 0.1)


def test_a_small_positive_turn_lifts_the_centre_and_keeps_the_edge_on_the_table():
    """The physical meaning of the sign: rotate the box about the screw by +1 degree."""
    rng = np.random.default_rng(4)
    for _ in range(20):
        yaw = rng.uniform(-np.pi, np.pi)
        rot = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
        extents = rng.uniform(0.03, 0.3, 3)
        box = OrientedBox(np.array([*rng.uniform(-1, 1, 2), extents[2] / 2]), rot, extents)
        for face in range(4):
            pivot = pivot_edge(box, face)
            t, (x, y, z) = np.radians(1.0), pivot.axis
            k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
            turn = np.eye(3) + np.sin(t) * k + (1 - np.cos(t)) * (k @ k)
            moved = turn @ (box.center - pivot.edge_mid) + pivot.edge_mid
            assert moved[2] > box.center[2]
            ends = (turn @ (pivot.env_points - pivot.edge_mid).T).T + pivot.edge_mid
            np.testing.assert_allclose(ends, pivot.env_points, atol=1e-12)  # the edge is the axis
            np.testing.assert_allclose(pivot.env_points[:, 2], 0.0, atol=1e-15)


def test_only_vertical_faces_pivot():
    box = OrientedBox(CENTER, np.eye(3), EXTENTS)
    for face in (-1, 4, 5):
        with pytest.raises(InvalidInputError, match="face"):
            pivot_edge(box, face)


def test_pivot_task_on_a_sampled_box_is_the_box_pivot():
    scene = box_scene(extents=(0.16, 0.06, 0.21), angle=0.6, origin=(0.5, 0.1, 0.0), n=4000, seed=2)
    truth = pivot_edge(OrientedBox(scene.center, scene.rotation, scene.extents), 0)
    task = pivot_task(scene.points, side=1)
    # The fitted box's axis 0 may point either way along the long side: compare as unsigned lines.
    far = pivot_task(scene.points, side=-1)
    near = min((task, far), key=lambda t: np.linalg.norm(t.edge_mid - truth.edge_mid))
    np.testing.assert_allclose(near.edge_mid, truth.edge_mid, atol=3e-3)
    np.testing.assert_allclose(near.axis, truth.axis, atol=1e-2)
    np.testing.assert_allclose(np.linalg.norm(np.diff(near.env_points, axis=0)), 0.06, atol=3e-3)
