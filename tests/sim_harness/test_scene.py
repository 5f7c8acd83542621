"""The world: renderer, layout, and every catalogue object resting stably and graspable."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pybullet as p
import pytest

from sim_harness.camera import look_at, render
from sim_harness.errors import NoObjectError, UnknownObjectError
from sim_harness.motion import rotation_angle
from sim_harness.objects import CATALOGUE, MAX_GRASP_WIDTH, ObjectSpec, get_object, object_names
from sim_harness.scene import DEFAULT_OBJECT_XY, TABLE_TOP_Z, Scene


@pytest.fixture(scope="module")
def scene() -> Iterator[Scene]:
    with Scene() as s:
        yield s


def test_scene_reports_renderer_and_layout(scene: Scene) -> None:
    assert scene.renderer in ("egl", "tiny")
    assert scene.renderer_flag in (p.ER_BULLET_HARDWARE_OPENGL, p.ER_TINY_RENDERER)
    assert len({scene.plane_id, scene.table_id, scene.robot_id}) == 3
    assert scene.table_height == TABLE_TOP_Z
    # getBasePositionAndOrientation gives the base's centre of mass; its URDF frame is the origin.
    com, orn = p.getBasePositionAndOrientation(scene.robot_id, physicsClientId=scene.client)
    local_com = p.getDynamicsInfo(scene.robot_id, -1, physicsClientId=scene.client)[3]
    assert np.allclose(np.subtract(com, local_com), 0.0) and np.allclose(orn, [0, 0, 0, 1])
    _, table_hi = p.getAABB(scene.table_id, physicsClientId=scene.client)
    assert table_hi[2] == pytest.approx(TABLE_TOP_Z, abs=0.005)


def test_catalogue_has_forty_unique_graspable_objects() -> None:
    assert len(CATALOGUE) >= 40
    assert len(set(object_names())) == len(CATALOGUE)
    for spec in CATALOGUE:
        assert spec.grasp_width <= MAX_GRASP_WIDTH, spec.name
        assert spec.mass > 0 and 0 < spec.lateral_friction <= 1.5, spec.name
        assert (spec.urdf is not None) == (spec.kind == "urdf"), spec.name
    assert {s.kind for s in CATALOGUE} == {"box", "cylinder", "urdf"}


def test_get_object_names_the_choices() -> None:
    assert get_object("sugar_box").size == (0.09, 0.045, 0.175)
    with pytest.raises(UnknownObjectError, match="choose one of"):
        get_object("piano")


@pytest.mark.parametrize("spec", CATALOGUE, ids=lambda s: s.name)
def test_every_object_rests_upright_on_the_table(scene: Scene, spec: ObjectSpec) -> None:
    body = scene.spawn(spec, DEFAULT_OBJECT_XY, 0.0, settle_steps=240)
    assert scene.object_id == body and scene.object_spec is spec
    settled = scene.object_pose()
    scene.step(240)
    later = scene.object_pose()
    # Still, on the table, where it was put, in its resting orientation.
    assert np.linalg.norm(later[:3, 3] - settled[:3, 3]) < 0.002
    assert rotation_angle(settled[:3, :3], later[:3, :3]) < np.radians(1.0)
    contacts = p.getContactPoints(body, scene.table_id, physicsClientId=scene.client)
    assert contacts, "not on the table"
    assert all(abs(c[6][2] - TABLE_TOP_Z) < 0.003 for c in contacts)
    assert not p.getContactPoints(body, scene.plane_id, physicsClientId=scene.client)
    lo, hi = scene.object_aabb()
    assert np.linalg.norm(0.5 * (lo[:2] + hi[:2]) - DEFAULT_OBJECT_XY) < 0.01
    spawn_rot = np.asarray(p.getMatrixFromQuaternion(p.getQuaternionFromEuler(spec.base_rpy))).reshape(3, 3)
    assert rotation_angle(spawn_rot, later[:3, :3]) < np.radians(5.0), "tipped over"
    assert np.allclose(hi - lo, spec.extents, atol=0.006), "catalogue extents are off"


def test_spawn_with_yaw_and_remove(scene: Scene) -> None:
    spec = get_object("juice_box")
    scene.spawn(spec, (0.5, -0.1), 0.6)
    pose = scene.object_pose()
    assert np.arctan2(pose[1, 0], pose[0, 0]) == pytest.approx(0.6, abs=0.01)
    assert pose[:3, 3] == pytest.approx([0.5, -0.1, TABLE_TOP_Z + 0.105 / 2], abs=0.002)
    scene.remove_object()
    assert scene.object_id is None
    with pytest.raises(NoObjectError, match="spawn"):
        scene.object_pose()


def test_two_scenes_coexist(scene: Scene) -> None:
    # The module's scene may hold EGL; new scenes then render with TinyRenderer (one EGL per process).
    with Scene() as a, Scene(use_egl=False) as b:
        assert len({scene.client, a.client, b.client}) == 3
        assert b.renderer == "tiny" and b.renderer_note
        if scene.renderer == "egl":
            assert a.renderer == "tiny" and "holds the EGL plugin" in a.renderer_note
        a.spawn(get_object("soda_can"), settle_steps=10)
        b.spawn(get_object("cracker_box"), (0.6, 0.1), settle_steps=10)
        assert a.object_aabb()[1][2] == pytest.approx(0.122, abs=0.003)
        assert b.object_aabb()[1][2] == pytest.approx(0.21, abs=0.003)
        view = look_at([0.3, 0.0, 0.45], [0.6, 0.05, 0.05])
        seen_a, seen_b = render(a, view), render(b, view)
        # Each renders its own object: the can is a smaller silhouette than the cracker box.
        area_a, area_b = seen_a.mask(a.require_object()).sum(), seen_b.mask(b.require_object()).sum()
        assert 0 < area_a < area_b
