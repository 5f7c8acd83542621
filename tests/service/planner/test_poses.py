"""The poses step's account of itself: what it tried and why it dropped the rest (``PoseChecks``)."""

from dataclasses import replace

import numpy as np
import pytest

from screwmetric.geometry.se3 import invert, transform_points
from screwmetric.geometry.synthetic import box_scene, sensor_scene
from service.planner.exact import scored_plans
from service.planner.faces import prepare
from service.planner.gripper import PANDA
from service.planner.pipeline import plan, plan_sequence
from service.planner.poses import rank_poses
from service.planner.task import ScrewSegment
from service.planner.types import POSE_REJECTIONS, PlanOptions


def partition_holds(checks) -> bool:
    """Every candidate is counted once: dropped at its first failed check, or feasible."""
    dropped = sum(getattr(checks, name) for name in POSE_REJECTIONS)
    return checks.candidates == 3 * (checks.centres - checks.steep) == dropped + checks.feasible


@pytest.mark.parametrize(("jaw_side", "too_wide"), [(0.074, True), (0.068, False)])
def test_an_opening_past_the_hand_is_named(scorer, jaw_side, too_wide):
    # Hand-worked: the fingers open the Panda's 5 mm clearance past each measured side, so a
    # 74 mm box needs 84 mm of the hand's 80 mm (every candidate too wide, no pose), and a 68 mm
    # one 78 mm (none too wide).
    scene = box_scene(extents=(0.2, jaw_side, 0.12))
    result = plan(scene.points, scene.screw, PlanOptions(env_contacts=scene.env), scorer=scorer)
    checks = result.pose_checks
    assert partition_holds(checks)
    assert checks.candidates > 0
    if too_wide:
        assert checks.too_wide == checks.candidates
        assert result.poses == () and checks.feasible == checks.returned == 0
    else:
        assert checks.too_wide == 0
        assert checks.returned == len(result.poses) == min(checks.feasible, 10) > 0
        assert all(p.width == pytest.approx(jaw_side + 2 * PANDA.clearance, abs=1e-3) for p in result.poses)


def test_too_deep_counts_the_centres_the_fingers_cannot_reach(scorer):
    # A 30 cm tall box 10 cm long: from the top the fingers reach 4.5 cm down, from an end 4.5 cm
    # in. Every occupied cell above the cut is a centre (a clean box: nothing leans), and which
    # of its three approaches are too deep follows from the cell's centre in {O} alone.
    scene = box_scene(extents=(0.1, 0.06, 0.3))
    threshold = 0.2
    result = plan(scene.points, scene.screw, PlanOptions(env_contacts=scene.env, threshold=threshold), scorer=scorer)
    (faces,) = result.contact_faces
    grid = result.grid
    cut = threshold * grid.score[grid.occupied].max()
    centres = transform_points(invert(faces.frame.transform()), grid.center[grid.occupied & (grid.score >= cut)])
    half_x, _, half_z = 0.5 * faces.frame.extents
    depth = np.stack([half_z - centres[:, 2], half_x - centres[:, 0], half_x + centres[:, 0]], axis=1)
    checks = result.pose_checks
    assert checks.centres == centres.shape[0] and checks.steep == 0
    assert checks.too_wide == 0
    assert checks.too_deep == int(np.count_nonzero(depth > PANDA.finger_depth)) > 0
    assert partition_holds(checks)


@pytest.mark.parametrize("heuristic", ["cells", "random"])
def test_the_checks_account_for_every_candidate_on_noisy_clouds(scorer, heuristic):
    for seed in range(3):
        scene = sensor_scene(n=6000, noise=0.001, outliers=0.02, table=0.3, neighbour=0.02, seed=seed)
        options = PlanOptions(env_contacts=scene.truth.env, segment="auto", heuristic=heuristic, max_poses=5)
        result = plan(scene.points, scene.truth.screw, options, scorer=scorer)
        checks = result.pose_checks
        assert partition_holds(checks)
        assert checks.returned == len(result.poses) == min(checks.feasible, 5)


def test_a_sequence_reports_each_grasps_checks(scorer):
    scene = box_scene()
    segment = ScrewSegment(scene.screw, 0.3, tuple(scene.env))
    result = plan_sequence(scene.points, [segment, segment], scorer=scorer)
    assert result.sequence is not None
    assert result.sequence.grasps[0].pose_checks == result.pose_checks
    for grasp in result.sequence.grasps:
        assert partition_holds(grasp.pose_checks)
        assert grasp.pose_checks.returned == len(grasp.poses) > 0


def test_a_shelf_over_the_object_turns_exactly_its_top_approaches_into_collisions(scorer):
    # A shelf 4 cm over the top: a hand from above meets it with its fingers or its palm wherever
    # its fingers reach the grasp centre (at most 4.5 cm down); a hand from an end stays below it
    # (its palm reaches 3.25 cm above the centre). Only the scene's points changed, so nothing
    # but collisions may change, and exactly the top approaches that were feasible collide now.
    scene = box_scene(extents=(0.16, 0.06, 0.12))
    opts = PlanOptions(env_contacts=scene.env, max_poses=1000)
    setup = prepare(scene.points, scene.screw, opts)
    plans, _, _ = scored_plans(setup, scorer, opts)
    cut = opts.threshold * max(float(fp.scores[fp.occupied].max()) for fp in plans)
    free, before = rank_poses(plans, cut, opts, setup.cloud.noise)
    tops = sum(p.approach_face == "+z" for p in free)
    assert tops > 0 and before.returned == before.feasible  # every feasible pose answered
    shelved = []
    for fp in plans:
        half = 0.5 * fp.faces.frame.extents
        xs, ys = np.meshgrid(np.arange(-half[0] - 0.05, half[0] + 0.05, 0.004), np.arange(-0.1, 0.1, 0.004))
        shelf = np.stack([xs.ravel(), ys.ravel(), np.full(xs.size, half[2] + 0.04)], axis=1)  # in {O}
        shelved.append(replace(fp, scene_local=shelf, _derived={}))
    blocked, after = rank_poses(shelved, cut, opts, setup.cloud.noise)
    assert [p.approach_face for p in blocked] == [p.approach_face for p in free if p.approach_face != "+z"]
    assert after.collides == before.collides + tops
    assert after.feasible == before.feasible - tops
    for name in ("centres", "steep", "candidates", "too_wide", "too_deep", "below_support"):
        assert getattr(after, name) == getattr(before, name)
