"""Shipped grippers, a request's gripper resolved against them, GraspGen's YAML, and plans that respect the hand."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from screwmetric.errors import InvalidInputError, ObjectTooWideError
from screwmetric.geometry.synthetic import sensor_scene
from service.convert import plan_params_to_domain
from service.http.bodies import params_from_query
from service.planner.gripper import PANDA
from service.planner.gripper_catalogue import (
    GRIPPERS,
    LENGTHS,
    ROBOTIQ_2F_85,
    gripper_from_graspgen,
    resolve_gripper,
)
from service.planner.pipeline import plan
from service.planner.types import PlanOptions

#: GraspGen's description of the 2F-85 (NVlabs/GraspGen, config/grippers/robotiq_2f_85.yaml): its
#: ``width`` and ``depth``, with the keys around them as that file has them.
GRASPGEN_2F_85 = """
_target_: graspsampling.hands.URDFHand
file_name: data/hands/robotiq_2f_85/urdf/robotiq_arg2f_85_model.urdf
approach_direction: [0., 0., 1.]
width: 0.085
depth: 0.130324
"""


@pytest.mark.parametrize("gripper", list(GRIPPERS.values()), ids=list(GRIPPERS))
def test_each_shipped_hand_closes_its_geometry(gripper):
    """Flange to palm face plus palm face to TCP is flange to TCP; the fingers hold what the opening admits."""
    assert gripper.palm_height + gripper.finger_depth == pytest.approx(gripper.tcp_offset, abs=1e-9)
    assert gripper.palm_length >= gripper.max_opening + 2 * gripper.finger_thickness - 0.03  # the linkage's span


def test_a_name_picks_the_description_and_given_lengths_override_it():
    assert resolve_gripper("franka_panda_hand", {}) is PANDA
    hand = resolve_gripper("robotiq_2f_85", {"clearance": 0.002})
    assert hand.max_opening == 0.085 and hand.clearance == 0.002 and hand.tcp_offset == ROBOTIQ_2F_85.tcp_offset
    inline = resolve_gripper("lab_hand", {k: 0.05 for k in LENGTHS})
    assert inline.name == "lab_hand" and inline.max_opening == 0.05


def test_an_unshipped_hand_must_give_every_length():
    with pytest.raises(InvalidInputError, match="missing") as info:
        resolve_gripper("lab_hand", {"max_opening": 0.1})
    assert info.value.field == "gripper" and "finger_depth" in info.value.message
    with pytest.raises(InvalidInputError, match="no length"):
        resolve_gripper("robotiq_2f_85", {"stroke": 0.1})
    with pytest.raises(InvalidInputError) as info:
        resolve_gripper("robotiq_2f_85", {"max_opening": -0.1})
    assert info.value.field == "gripper.max_opening"


def test_graspgens_yaml_imports_and_agrees_with_the_description_read_off_robotiqs():
    config = yaml.safe_load(GRASPGEN_2F_85)
    hand = gripper_from_graspgen(config, name="graspgen_2f_85", base="robotiq_2f_85")
    assert hand["max_opening"] == 0.085 and hand["tcp_offset"] == 0.130324
    assert abs(hand["tcp_offset"] - ROBOTIQ_2F_85.tcp_offset) < 1e-4  # two sources, one hand
    resolved = resolve_gripper(hand.pop("name"), hand)
    assert resolved.palm_height + resolved.finger_depth == pytest.approx(resolved.tcp_offset)
    with pytest.raises(InvalidInputError) as info:
        gripper_from_graspgen({"depth": 0.13}, name="x", base="robotiq_2f_85")
    assert info.value.field == "width"


def _plan(jaw_side: float, gripper: dict[str, object]):
    """A noisy box with 2 % strays whose narrow side is ``jaw_side``, planned for a pivot with the request's gripper."""
    scene = sensor_scene(extents=(0.16, jaw_side, 0.2), n=8000, noise=0.001, outliers=0.02, seed=5)
    truth = scene.truth
    query = [
        ("screw_l", ",".join(map(str, truth.screw.l))),
        ("screw_m", ",".join(map(str, truth.screw.m))),
        *[("env_contact", ",".join(map(str, [*e.point, *e.normal]))) for e in truth.env],
        ("gripper", json.dumps(gripper)),
        ("rerank", "0"),
    ]
    task, options = plan_params_to_domain(params_from_query(query))
    assert isinstance(options, PlanOptions)
    return plan(scene.points, task, options)


def test_a_robotiq_2f_85_plan_never_opens_past_85_mm_where_the_panda_cannot_grasp():
    """74 mm and 5 mm of clearance a side is 84 mm: over the Panda's 80, inside the 2F-85's 85."""
    assert _plan(0.074, {"name": "franka_panda_hand"}).poses == ()
    result = _plan(0.074, {"name": "robotiq_2f_85"})
    assert result.poses and result.gripper.name == "robotiq_2f_85"
    widths = np.array([p.width for p in result.poses])
    assert np.all(widths <= 0.085 + 1e-12) and np.all(widths >= 0.074 + 0.008)  # the side and most of the clearance
    spans = np.array([np.linalg.norm(p.contacts[0] - p.contacts[1]) for p in result.poses])
    assert np.all(spans <= widths - 0.005)  # the fingers open past the contacts they close on


def test_a_robotiq_2f_140_grasps_a_box_too_wide_for_the_2f_85():
    with pytest.raises(ObjectTooWideError):
        _plan(0.12, {"name": "robotiq_2f_85"})
    result = _plan(0.12, {"name": "robotiq_2f_140"})
    assert result.poses and all(0.117 <= p.width <= 0.14 for p in result.poses)
