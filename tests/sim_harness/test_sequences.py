"""Sequence tasks in the harness (issue #14): their segments, the screws sent, and one tumble run.

Oracles: the tasks' definitions on a box written out by hand; a screw moved by a hand-worked
motion; the planner's convention (screws as at the start, table contacts where they are at each
segment's start); and, in simulation, the executed turns against the commanded ones.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from screwgrasp_client import GraspClient

from screwmetric.geometry.obb import OrientedBox
from screwmetric.geometry.screw import screw_transform
from sim_harness.execute import SUCCESS_FRACTION
from sim_harness.objects import get_object
from sim_harness.sequences import SEQUENCE_TASKS, carried, eligible, moved, planned_screws, sequence_segments
from sim_harness.study import Study, StudyConfig, study_objects

BOX = OrientedBox(np.array([0.5, 0.1, 0.105]), np.eye(3), np.array([0.16, 0.06, 0.21]))


def test_the_segments_as_defined():
    pivot_pour = sequence_segments("pivot_pour", BOX)
    assert [s.name for s in pivot_pour] == ["pivot", "pour"]
    assert np.degrees(pivot_pour[0].angle) == pytest.approx(30.0) and pivot_pour[1].lift == pytest.approx(0.05)
    there, back = sequence_segments("pour_return", BOX)
    np.testing.assert_allclose(back.axis, there.axis)
    assert back.angle == -there.angle and back.lift == 0.0
    up, down, far = sequence_segments("tumble", BOX)
    assert down.angle == -up.angle
    np.testing.assert_allclose(up.env_points, down.env_points)
    # the far pivot's edge is the opposite bottom edge: 16 cm away along the long axis
    assert abs(far.env_points[:, 0].mean() - up.env_points[:, 0].mean()) == pytest.approx(0.16)
    with pytest.raises(ValueError):
        sequence_segments("juggle", BOX)


def test_a_screw_moves_with_the_object():
    # 90 degrees about z through the origin takes x to y: the pour axis along x becomes one along y
    pour = sequence_segments("pour_return", BOX)[0]
    turned = moved(pour, screw_transform([0, 0, 1], [0, 0, 0], np.pi / 2))
    np.testing.assert_allclose(turned.axis, [0.0, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(turned.point, [-pour.point[1], pour.point[0], pour.point[2]], atol=1e-12)


def test_a_run_carries_each_screw_through_the_turns_before_it():
    # hand-worked: a turn about its own axis leaves that axis; the pour's lift carries the return's
    # screw up by the lift; up and back down about one edge leave the far edge where it was
    there, back = sequence_segments("pour_return", BOX)
    first, later = carried([there, back])
    np.testing.assert_array_equal(first.axis, there.axis)
    np.testing.assert_array_equal(first.point, there.point)
    np.testing.assert_allclose(later.axis, back.axis, atol=1e-12)
    np.testing.assert_allclose(later.point, back.point + np.array([0.0, 0.0, there.lift]), atol=1e-12)
    up, down, far = sequence_segments("tumble", BOX)
    moved_far = carried([up, down, far])[2]
    np.testing.assert_allclose(moved_far.axis, far.axis, atol=1e-12)
    np.testing.assert_allclose(moved_far.env_points, far.env_points, atol=1e-12)


def test_the_screws_sent_follow_the_planner_s_convention():
    up, down, far = sequence_segments("tumble", BOX)
    sent = planned_screws([up, down, far])
    for seg, task in zip(sent, (up, down, far), strict=True):  # every screw as at the start
        np.testing.assert_allclose(seg["axis"], task.axis)
        np.testing.assert_allclose(seg["point"], task.point)
        assert seg["angle"] == task.angle
    # the turn about the pivot edge leaves the edge where it was; after up and down, nothing moved
    np.testing.assert_allclose([p for p, _ in sent[1]["env_contacts"]], up.env_points, atol=1e-12)
    np.testing.assert_allclose([p for p, _ in sent[2]["env_contacts"]], far.env_points, atol=1e-12)
    # the table's normal is the world's up in every segment, tilted object or not (the pivot back
    # starts with the box tilted 30 degrees on its edge; the table under it is not)
    for seg in sent:
        np.testing.assert_allclose([n for _, n in seg["env_contacts"]], [[0.0, 0.0, 1.0]] * 2, atol=1e-12)


@pytest.mark.parametrize("name", SEQUENCE_TASKS)
def test_every_sequence_has_objects(name):
    assert sum(eligible(o, name) for o in study_objects()) >= 4


def test_a_tumble_runs_end_to_end_with_its_regrasp(base_url, tmp_path):
    config = StudyConfig(objects=0, screws=0, tasks=("tumble",), task_trials=1, seed=0, baseline=False)
    with GraspClient(base_url) as client:
        summary = Study(client, tmp_path / "out", config).run()
    assert summary.by_task["tumble"]["executed"] == 1
    doc = json.loads(next((tmp_path / "out" / "sequences").glob("*.json")).read_text())
    outcome = doc["outcome"]
    assert doc["object"] == get_object(doc["object"]).name
    assert outcome["success"], outcome
    assert len(outcome["segments"]) == 3
    for seg in outcome["segments"]:  # every executed turn in the commanded sense, most of it
        assert seg["turned_deg"] * np.sign(seg["commanded_deg"]) >= SUCCESS_FRACTION * abs(seg["commanded_deg"])
    assert outcome["regrasps"] == outcome["regrasps_planned"]
