"""Task screws on an object's box (given, or fitted to a cloud), and the turn measured about a task axis."""

import numpy as np
import pytest

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.obb import OrientedBox
from screwmetric.geometry.screw import rodrigues
from screwmetric.geometry.synthetic import box_scene
from sim_harness.tasks import make_task, make_task_from_points, object_box, turned_angle


@pytest.fixture()
def cloud():
    return box_scene(extents=(0.16, 0.06, 0.21), angle=0.4, origin=(0.55, 0.05, 0.0), n=3000, seed=1).points


def test_pivot_edge_is_the_bottom_edge_nearer_the_robot(cloud):
    task = make_task_from_points("pivot", cloud)
    box = task.box
    assert box.extents == pytest.approx([0.16, 0.06, 0.21], abs=2e-3)
    assert task.point[2] == pytest.approx(0.0, abs=2e-3)  # on the table
    assert np.linalg.norm(task.point[:2]) < np.linalg.norm(box.center[:2])  # the end facing the base
    assert abs(task.axis @ box.rotation[:, 1]) == pytest.approx(1.0)  # along the narrow axis
    lift = np.cross(task.axis, box.center - task.point)[2]
    assert lift > 0  # a positive turn lifts the centre of mass
    assert task.env_points.shape == (2, 3) and np.allclose(task.env_normals, [0, 0, 1])
    assert np.allclose(task.env_points[:, 2], 0.0, atol=2e-3)
    assert np.linalg.norm(task.env_points[0] - task.env_points[1]) == pytest.approx(0.06, abs=2e-3)
    assert np.degrees(task.angle) == pytest.approx(30.0) and task.lift == 0.0


def test_tasks_on_a_given_box_use_its_edges_exactly():
    R = rodrigues([0, 0, 1], 0.4)
    box = OrientedBox(np.array([0.55, 0.05, 0.105]), R, np.array([0.16, 0.06, 0.21]))
    long_axis, narrow_axis = R[:, 0], R[:, 1]
    # The two bottom edges across the long axis; the pivot takes the one nearer the base (origin).
    mids = [box.center + s * 0.08 * long_axis - [0, 0, 0.105] for s in (1, -1)]
    near = min(mids, key=lambda m: np.linalg.norm(m[:2]))
    task = make_task("pivot", box)
    assert np.allclose(task.point, near, atol=1e-12) and task.box is box
    assert np.allclose(
        sorted(map(tuple, task.env_points)), sorted(map(tuple, [near - 0.03 * narrow_axis, near + 0.03 * narrow_axis]))
    )
    assert np.allclose(np.abs(task.axis), np.abs(narrow_axis))
    far = make_task("pivot", box, side=1 if np.allclose(near, mids[1]) else -1)
    assert np.allclose(far.point, mids[0] if np.allclose(near, mids[1]) else mids[1])
    assert np.allclose(make_task("pour", box).point, [0.55, 0.05, 0.21 + 0.02])
    assert np.allclose(make_task("screw", box).point, box.center)


def test_pour_screw_and_random(cloud):
    pour = make_task_from_points("pour", cloud)
    assert pour.axis[2] == pytest.approx(0.0) and pour.point[2] == pytest.approx(0.21 + 0.02, abs=3e-3)
    screw = make_task_from_points("screw", cloud)
    assert np.allclose(screw.axis, [0, 0, 1]) and screw.lift > 0
    a = make_task_from_points("random", cloud, rng=np.random.default_rng(3))
    b = make_task_from_points("random", cloud, rng=np.random.default_rng(3))
    assert np.allclose(a.axis, b.axis) and np.linalg.norm(a.axis) == pytest.approx(1.0)
    assert np.abs(a.point - a.box.center).max() <= 0.1
    with pytest.raises(InvalidInputError):
        make_task_from_points("random", cloud)
    with pytest.raises(InvalidInputError):
        make_task_from_points("juggle", cloud)


def test_box_reaches_the_table_when_the_bottom_is_hidden(cloud):
    above = cloud[cloud[:, 2] > 0.01]  # the camera misses the lowest centimetre
    assert object_box(above).extents[2] == pytest.approx(0.21, abs=2e-3)


def test_turned_angle_is_the_component_about_the_axis():
    R0 = rodrigues([0, 0, 1], 0.7)
    R1 = rodrigues([1, 0, 0], 0.5) @ R0
    assert turned_angle(R0, R1, [1, 0, 0]) == pytest.approx(0.5)
    assert turned_angle(R0, R1, [-1, 0, 0]) == pytest.approx(-0.5)
    assert turned_angle(R0, R1, [0, 1, 0]) == pytest.approx(0.0, abs=1e-12)
    assert turned_angle(R0, R0, [0, 0, 1]) == 0.0
    assert abs(turned_angle(np.eye(3), rodrigues([0, 1, 0], np.pi), [0, 1, 0])) == pytest.approx(np.pi)
