"""Re-scoring given grasps (service.planner.rescore) against true surfaces and an independent SOCP.

Oracles: the true sizes and face normals of the synthetic objects, the cvxpy reference solver at
the true contacts, and the metric's invariants (without environment contacts eta depends only on
the screw's direction).
"""

import numpy as np
import pytest

from screwmetric.geometry.screw import screw_from_axis_point
from screwmetric.geometry.se3 import invert, transform_points
from screwmetric.geometry.synthetic import sensor_scene, yaw
from screwmetric.socp import solve_reference
from screwmetric.socp.problem import MetricParams, make_instance
from service.planner.grasp_conventions import convention_from_tcp
from service.planner.rescore import score_grasps
from service.planner.task import ScrewSegment, TaskLoad
from service.planner.types import PlanOptions

#: A 16 x 6 x 21 cm box standing at (0.5, 0, 0), 1 mm depth noise (a D415 at 0.4 m).
BOX = sensor_scene(extents=(0.16, 0.06, 0.21), angle=0.0, origin=(0.5, 0.0, 0.0), noise=0.001, seed=1)


def tcp(position, approach, closing):
    """``T_request,tcp``: z = approach, y = closing, x = y x z."""
    z, y = np.asarray(approach, float), np.asarray(closing, float)
    T = np.eye(4)
    T[:3, :3] = np.stack([np.cross(y, z), y, z], axis=1)
    T[:3, 3] = position
    return T


def top_down(dx, depth=0.02, closing=(0.0, 1.0, 0.0), centre=(0.5, 0.0), top=0.21):
    """A top-down grasp ``dx`` along x from the centre, the TCP ``depth`` below the top."""
    return tcp([centre[0] + dx, centre[1], top - depth], [0, 0, -1], closing)


def cylinder_cloud(rng, r=0.03, h=0.18, n=20000, noise=0.001, centre=(0.45, -0.1)):
    """A standing cylinder as a camera above and in front sees it: the near half of the side and the top."""
    side = int(0.75 * n)
    theta = rng.uniform(-np.pi, 0.0, side)  # the half facing -y
    pts = np.stack([r * np.cos(theta), r * np.sin(theta), rng.uniform(0.0, h, side)], axis=1)
    rad, ang = r * np.sqrt(rng.uniform(0, 1, n - side)), rng.uniform(0, 2 * np.pi, n - side)
    top = np.stack([rad * np.cos(ang), rad * np.sin(ang), np.full(n - side, h)], axis=1)
    cloud = np.vstack([pts, top]) + rng.normal(0.0, noise, (n, 3))
    return cloud + np.array([centre[0], centre[1], 0.0])


def test_a_boxs_contacts_lie_on_its_faces_with_the_faces_normals():
    result = score_grasps(
        BOX.points, BOX.truth.screw, np.stack([top_down(dx) for dx in (-0.05, 0.0, 0.05)]), PlanOptions()
    )
    for c in result.candidates:
        assert c.graspable, c.detail
        # the true faces: y = -+0.03 in the world, inward normals +-y
        np.testing.assert_allclose(c.contacts[:, 1], [-0.03, 0.03], atol=1e-3)
        assert c.width == pytest.approx(0.06, abs=2e-3)
        assert c.normals[0] @ [0, 1, 0] > np.cos(np.radians(6)) and c.normals[1] @ [0, -1, 0] > np.cos(np.radians(6))
        # the opening clears the noisy faces (4 sigma + the margin, or the hand's clearance) and never the hand's
        assert 0.06 + 0.009 < c.opening <= 0.08


def test_a_cylinders_contacts_give_its_true_diameter_whatever_the_closing_direction(rng):
    r, h = 0.03, 0.18
    cloud = cylinder_cloud(rng, r, h)
    grasps = [
        top_down(0.0, 0.03, (np.cos(a), np.sin(a), 0.0), centre=(0.45, -0.1), top=h) for a in np.radians([0, 35, 90])
    ]
    result = score_grasps(cloud, screw_from_axis_point([0, 0, 1], [0.45, -0.1, 0]), np.stack(grasps), PlanOptions())
    for c in result.candidates:
        assert c.graspable, c.detail
        # the true diameter, not a box's diagonal (the layer's median sits up to a millimetre inside a curved crest)
        assert 2 * r - 3e-3 <= c.width <= 2 * r + 1e-3
        # each normal is the surface's there: radial, inward (a side the camera never saw: the top's rim, the pad's)
        radial = c.contacts[:, :2] - [0.45, -0.1]
        inward = -radial / np.linalg.norm(radial, axis=1, keepdims=True)
        np.testing.assert_allclose(np.linalg.norm(radial, axis=1), r, atol=2e-3)
        assert np.all(np.einsum("ij,ij->i", c.normals[:, :2], inward) > np.cos(np.radians(10)))


def test_normals_come_from_the_cloud_a_slanted_face_tilts_them():
    """A box turned 20 degrees about the vertical under a hand closing along world y."""
    turned = sensor_scene(extents=(0.05, 0.05, 0.2), angle=np.radians(20), origin=(0.5, 0.0, 0.0), noise=0.0005, seed=2)
    (c,) = score_grasps(turned.points, turned.truth.screw, top_down(0.0, 0.03, top=0.2)[None], PlanOptions()).candidates
    assert c.graspable, c.detail
    rot = yaw(np.radians(20))
    faces = np.concatenate([rot[:, :2], -rot[:, :2]], axis=1).T  # the four side faces' outward normals
    for normal in c.normals:  # inward, so the outward normal of the face it lies on is -normal
        best = max(faces, key=lambda f: float(-normal @ f))
        assert -normal @ best > np.cos(np.radians(5))
        assert abs(normal @ [0, 1, 0]) < np.cos(np.radians(12))  # not the pads' normal


def test_each_reason_a_candidate_cannot_grasp():
    grasps = {
        "graspable": top_down(0.0),
        "too_wide": top_down(0.0, closing=(1.0, 0.0, 0.0)),  # across the 16 cm side
        "no_contact": top_down(0.0, depth=-0.1),  # 10 cm above the top
        "collides": top_down(0.0, depth=0.08),  # the palm 3.5 cm into the top
        # from the +x side, the fingers' lower edge 1 cm into the table
        "below_support": tcp([0.56, 0.0, 0.001], [-1, 0, 0], [0, 1, 0]),
    }
    result = score_grasps(BOX.points, BOX.truth.screw, np.stack(list(grasps.values())), PlanOptions())
    by_index = {c.index: c for c in result.candidates}
    for k, expected in enumerate(grasps):
        c = by_index[k]
        assert (c.reason or "graspable") == expected, (expected, c.detail)
        assert c.graspable == (expected == "graspable")
        assert (c.eta is None) == (expected != "graspable")
    assert [c.reason for c in result.candidates] == [None, "no_contact", "too_wide", "collides", "below_support"]


def test_no_candidates_score_to_an_empty_ranking_and_one_scores_as_in_a_batch():
    assert score_grasps(BOX.points, BOX.truth.screw, np.zeros((0, 4, 4)), PlanOptions()).candidates == ()
    grasps = np.stack([top_down(dx) for dx in (-0.03, 0.0, 0.03)])
    batch = score_grasps(BOX.points, BOX.truth.screw, grasps, PlanOptions()).candidates
    for k in range(3):  # a candidate's answer does not depend on the others in its batch
        alone = score_grasps(BOX.points, BOX.truth.screw, grasps[k : k + 1], PlanOptions()).candidates[0]
        mine = next(c for c in batch if c.index == k)
        assert alone.reason == mine.reason and alone.opening == mine.opening
        np.testing.assert_array_equal(alone.contacts, mine.contacts)
        np.testing.assert_allclose(alone.normals, mine.normals, atol=1e-12)
        assert alone.eta == pytest.approx(mine.eta, abs=1e-9)


def test_eta_is_the_reference_socp_at_the_true_contacts_and_ranks_the_candidates():
    """The pivot of the box about its bottom edge: etas match cvxpy's at the true faces, and the order is theirs."""
    dxs = np.array([-0.06, -0.03, 0.0, 0.03, 0.06])
    env = BOX.truth.env
    opts = PlanOptions(env_contacts=env)
    result = score_grasps(BOX.points, BOX.truth.screw, np.stack([top_down(dx) for dx in dxs]), opts)
    to_o = invert(result.object_frame)
    truth = []
    for c in sorted(result.candidates, key=lambda c: c.index):
        true_contacts = np.array([[0.5 + dxs[c.index], y, c.contacts[0, 2]] for y in (-0.03, 0.03)])
        local = transform_points(to_o, true_contacts)
        n = to_o[:3, :3] @ np.array([[0, 1.0, 0], [0, -1.0, 0]]).T
        env_o = transform_points(to_o, np.array([e.point for e in env]))
        instance = make_instance(
            local[0], n[:, 0], local[1], n[:, 1], to_o[:3, :3] @ BOX.truth.screw.l, env_o, [[0, 0, 1.0]] * len(env)
        )
        # the box centre in {O} is the origin; the pivot's moment arm needs the screw's line: give the env in {O}
        truth.append(solve_reference(instance, MetricParams()).eta)
        assert c.eta == pytest.approx(truth[-1], abs=0.03 * abs(truth[-1]) + 0.02)
    order = [c.index for c in result.candidates]
    assert order == list(np.argsort(-np.array(truth), kind="stable"))


#: Top-down grasps near the centre of mass: a pour about x holds there (farther out the fingers'
#: torsion cannot carry gravity's moment about the grasp axis: infeasible).
NEAR_CENTRE = np.stack([top_down(dx) for dx in (-0.02, 0.0, 0.02)])


def test_without_environment_contacts_eta_depends_only_on_the_screws_direction():
    grasps = NEAR_CENTRE
    here = score_grasps(BOX.points, screw_from_axis_point([1, 0, 0], [0.5, 0, 0.1]), grasps, PlanOptions())
    there = score_grasps(BOX.points, screw_from_axis_point([1, 0, 0], [0.9, -0.3, 0.7]), grasps, PlanOptions())
    assert [c.eta for c in here.candidates] == pytest.approx([c.eta for c in there.candidates], rel=1e-6)


def test_a_heavier_object_has_a_smaller_eta_and_a_sequence_scores_each_segment():
    grasps = NEAR_CENTRE
    pour = screw_from_axis_point([1, 0, 0], [0.5, 0.0, 0.15])
    light = score_grasps(BOX.points, pour, grasps, PlanOptions())
    heavy = score_grasps(BOX.points, pour, grasps, PlanOptions(load=TaskLoad(mass=1.5)))
    by = {c.index: c.eta for c in light.candidates}
    assert all(v is not None for v in by.values())
    for c in heavy.candidates:
        assert c.eta is None or c.eta < by[c.index]
    # a sequence of the same screw with no turn scores each segment as the one screw
    twice = (ScrewSegment(pour, 0.0), ScrewSegment(pour, 0.0))
    seq = score_grasps(BOX.points, twice, grasps, PlanOptions())
    for c in seq.candidates:
        assert c.segment_etas == pytest.approx((by[c.index], by[c.index]), rel=1e-6)
    # turned a quarter about the vertical first, the pour's axis still moves with the object: eta is
    # invariant to a turn about gravity (gravity in {O} unchanged), so the pour scores as it does alone
    alone = {
        c.index: c.segment_etas[0]
        for c in score_grasps(BOX.points, (ScrewSegment(pour, 0.3),), grasps, PlanOptions()).candidates
    }
    turned = (ScrewSegment(screw_from_axis_point([0, 0, 1], [0.5, 0, 0]), np.pi / 2), ScrewSegment(pour, 0.3))
    seq = score_grasps(BOX.points, turned, grasps, PlanOptions())
    for c in seq.candidates:
        assert c.segment_etas[1] == pytest.approx(alone[c.index], rel=1e-6)
        assert c.eta == pytest.approx(min(c.segment_etas), rel=1e-9)


def test_a_pour_is_scored_at_its_hardest_point_along_the_turn():
    """A 0.9 rad pour about x is scored at its start, 0.45 and 0.9 rad (steps of at most 30 degrees): the least eta.

    Oracle: the cvxpy reference at each candidate's contacts, gravity turned by hand
    (``R_x(theta)^T g = (0, -g sin theta, -g cos theta)``), the centre of mass raised 3 cm.
    """
    pour = screw_from_axis_point([1, 0, 0], [0.5, 0.0, 0.23])
    com = (0.5, 0.0, 0.135)
    load = TaskLoad(mass=0.5, com=com)
    result = score_grasps(BOX.points, (ScrewSegment(pour, 0.9),), NEAR_CENTRE, PlanOptions(load=load))
    to_o = invert(result.object_frame)
    rot = to_o[:3, :3]
    for c in result.candidates:
        local, n = transform_points(to_o, c.contacts), c.normals @ rot.T
        etas = []
        for theta in (0.0, 0.45, 0.9):
            g = rot @ np.array([0.0, -9.81 * np.sin(theta), -9.81 * np.cos(theta)])
            params = MetricParams(mass=0.5, gravity=tuple(g), com=tuple(transform_points(to_o, np.array([com]))[0]))
            instance = make_instance(local[0], n[0], local[1], n[1], rot @ pour.l)
            etas.append(solve_reference(instance, params).eta)
        assert c.eta == pytest.approx(min(etas), abs=1e-4)
        assert c.segment_etas == pytest.approx((min(etas),), abs=1e-4)
        assert min(etas) < etas[0] - 0.01  # the turn's hardest point is not its start: the test can tell


def test_the_same_grasps_in_another_convention_score_identically():
    grasps = np.stack([top_down(dx) for dx in (-0.04, 0.0, 0.04)])
    ours = score_grasps(BOX.points, BOX.truth.screw, grasps, PlanOptions())
    from service.planner.grasp_conventions import tcp_from_convention

    theirs = tcp_from_convention(
        convention_from_tcp(grasps, "graspgen", PlanOptions().gripper), "graspgen", PlanOptions().gripper
    )
    again = score_grasps(BOX.points, BOX.truth.screw, theirs, PlanOptions())
    assert [c.eta for c in again.candidates] == pytest.approx([c.eta for c in ours.candidates], rel=1e-9)


def test_a_given_opening_narrower_than_the_object_is_too_wide():
    wide, narrow = top_down(0.0), top_down(0.0)
    result = score_grasps(
        BOX.points, BOX.truth.screw, np.stack([wide, narrow]), PlanOptions(), openings=np.array([0.08, 0.05])
    )
    by = {c.index: c for c in result.candidates}
    assert by[0].graspable
    assert by[1].reason == "too_wide"  # the fingers come down 5 cm apart on a 6 cm box: on it, both


def test_the_named_hand_closes_the_fingers_a_2f85_takes_what_the_panda_cannot():
    """A 7.4 cm box side, 1 mm noise: the Panda's 8 cm cannot clear it; Robotiq's 2F-85 (8.5 cm) takes it."""
    from service.planner.gripper_catalogue import GRIPPERS

    wide = sensor_scene(extents=(0.16, 0.074, 0.21), angle=0.0, origin=(0.5, 0.0, 0.0), noise=0.001, seed=5)
    grasp = top_down(0.0)[None]
    panda = score_grasps(wide.points, wide.truth.screw, grasp, PlanOptions()).candidates[0]
    robotiq = score_grasps(wide.points, wide.truth.screw, grasp, PlanOptions(gripper=GRIPPERS["robotiq_2f_85"]))
    (c,) = robotiq.candidates
    assert panda.reason in ("too_wide", "collides")  # its fingers come down on the noisy faces
    assert c.graspable, c.detail
    assert c.width == pytest.approx(0.074, abs=2e-3) and 0.074 < c.opening <= 0.085


def test_a_grasp_and_its_twin_keep_the_order_they_were_given_in():
    # A top-down grasp, the same with the wrist turned over (closing along -y), and the same again
    # 0.1 micrometre lower: one grasp three times, whose etas differ by solver noise and the shift.
    # Oracle: physically equal candidates rank in the caller's order, whichever order that is.
    grasp = top_down(0.0)
    twin = tcp(grasp[:3, 3], [0, 0, -1], [0, -1.0, 0])
    shifted = grasp.copy()
    shifted[2, 3] -= 1e-7
    opts = PlanOptions(env_contacts=BOX.truth.env)
    for order in ([0, 1, 2], [2, 1, 0], [1, 0, 2], [2, 0, 1]):
        result = score_grasps(BOX.points, BOX.truth.screw, np.stack([(grasp, twin, shifted)[k] for k in order]), opts)
        assert [c.index for c in result.candidates] == [0, 1, 2]
        etas = [c.eta for c in result.candidates]
        assert max(etas) - min(etas) < 1e-6 and len({c.score for c in result.candidates}) == 1
