"""Tasks as sequences of screws (issue #14): the object's motion, each segment's world, the fewest grasps.

Oracles: screw motions worked out by hand; gravity and table contacts carried into the moved
object's frame by hand (``R^T g``, ``M^-1 e``); the fewest grasps by brute force over every split
of the sequence into consecutive runs, on regions taken from independent single-screw plans (the
exact SOCP's); and the single-screw plan itself for a sequence of one segment.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.obb import OrientedBox
from screwmetric.geometry.pivot import EnvContact, pivot_edge
from screwmetric.geometry.screw import screw_from_axis_point, screw_motion, transform_screw
from screwmetric.geometry.se3 import invert, transform_points
from screwmetric.geometry.synthetic import sensor_scene
from screwmetric.socp import solve_reference
from screwmetric.socp.problem import MetricParams, make_instance
from service.planner.faces import prepare
from service.planner.pipeline import plan, plan_sequence
from service.planner.sequence import grasp_runs, hand_screw, segment_motions, segment_setup, turn_motions
from service.planner.task import ScrewSegment, TaskLoad
from service.planner.types import PlanOptions

BOX = (0.16, 0.06, 0.21)


def fewest_runs(regions: list[np.ndarray]) -> int:
    """The fewest consecutive runs whose regions share a cell, over every split (brute force)."""
    n = len(regions)
    best = n
    for cuts in itertools.product([False, True], repeat=n - 1):
        bounds = [0, *[i + 1 for i, cut in enumerate(cuts) if cut], n]
        runs = list(itertools.pairwise(bounds))
        if all(np.logical_and.reduce(regions[a:b]).any() for a, b in runs):
            best = min(best, len(runs))
    return best


@pytest.mark.parametrize("seed", range(40))
def test_the_greedy_runs_are_the_fewest(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 7))
    regions = [rng.random((2, 4)) < rng.uniform(0.2, 0.7) for _ in range(n)]
    for r in regions:  # every segment has a region (the planner's always holds its best cell)
        r.flat[rng.integers(r.size)] = True
    runs = grasp_runs([[r[:1], r[1:]] for r in regions])  # two "face pairs" of one row each
    assert len(runs) == fewest_runs(regions)
    assert runs[0][0] == 0 and runs[-1][1] == n - 1
    assert all(b + 1 == c for (_, b), (c, _) in itertools.pairwise(runs))  # consecutive, no gap


def test_a_turn_moves_a_point_as_worked_by_hand():
    # 90 degrees about z through (1, 0, 0): the origin goes to (1, -1, 0)
    turn = screw_motion(screw_from_axis_point([0, 0, 1], [1, 0, 0]), np.pi / 2)
    np.testing.assert_allclose(turn @ [0, 0, 0, 1], [1, -1, 0, 1], atol=1e-12)


def test_later_screws_move_with_the_object():
    """``M_3 = M_2 exp([S_2] t_2)``: the same as turning about the second screw where the first turn took it."""
    s1 = screw_from_axis_point([0, 0, 1], [0.1, 0.0, 0.0])
    s2 = screw_from_axis_point([1, 0, 0], [0.0, 0.05, 0.2])
    motions = segment_motions([ScrewSegment(s1, 0.7), ScrewSegment(s2, -0.4)])
    first = screw_motion(s1, 0.7)
    moved = transform_screw(first, s2)  # the second screw after the first turn, world frame
    np.testing.assert_allclose(motions[0], np.eye(4))
    np.testing.assert_allclose(motions[1], first, atol=1e-12)
    np.testing.assert_allclose(motions[2], screw_motion(moved, -0.4) @ first, atol=1e-12)


def test_a_tilted_segment_sees_gravity_and_the_table_where_they_are():
    scene = sensor_scene(extents=BOX, n=3000, noise=0.0005)
    setup = prepare(scene.points, scene.truth.screw, PlanOptions())
    theta = 0.4
    motion = screw_motion(screw_from_axis_point([1, 0, 0], [0, 0, 0]), theta)  # a tilt about the request's x
    table = EnvContact((0.3, 0.1, 0.0), (0.0, 0.0, 1.0))
    seg = ScrewSegment(scene.truth.screw, 0.1, (table,))
    moved = segment_setup(setup, seg, motion, PlanOptions())
    c, s = np.cos(theta), np.sin(theta)
    g_start = np.array([0.0, -9.81 * s, -9.81 * c])  # R_x(theta)^T (0, 0, -9.81), by hand
    back = np.array([0.3, 0.1 * c, -0.1 * s])  # R_x(theta)^T e, by hand
    n_back = np.array([0.0, s, c])
    for fp in moved.faces:
        rot = fp.to_object[:3, :3]
        assert fp.params is not None
        np.testing.assert_allclose(fp.params.gravity, rot @ g_start, atol=1e-9)
        np.testing.assert_allclose(fp.env_points[0], rot @ back + fp.to_object[:3, 3], atol=1e-9)
        np.testing.assert_allclose(fp.env_normals[0], rot @ n_back, atol=1e-9)
    # a turn about the vertical leaves gravity as it was: the network's parameters still hold
    level = segment_setup(setup, seg, screw_motion(screw_from_axis_point([0, 0, 1], [0.5, 0, 0]), 1.0), PlanOptions())
    assert all(fp.params is None for fp in level.faces)


def test_one_segment_plans_as_one_screw(scorer):
    """A segment with no turn is scored where it starts, as one screw is (a turn is sampled: below)."""
    scene = sensor_scene(extents=BOX, n=4000, noise=0.001, outliers=0.02)
    one = plan(scene.points, scene.truth.screw, PlanOptions(env_contacts=scene.truth.env), scorer=scorer)
    seq = plan_sequence(scene.points, [ScrewSegment(scene.truth.screw, 0.0, scene.truth.env)], scorer=scorer)
    assert seq.sequence is not None and seq.sequence.single_grasp and seq.sequence.regrasps == 0
    np.testing.assert_array_equal(seq.region_indices, one.region_indices)
    assert len(seq.poses) == len(one.poses)
    for a, b in zip(seq.poses, one.poses, strict=True):
        np.testing.assert_array_equal(a.matrix, b.matrix)
    grasp = seq.sequence.grasps[0]
    np.testing.assert_allclose(grasp.object_pose, one.object_frame)
    assert grasp.set_down_pose is None
    for a, b in zip(grasp.poses, one.poses, strict=True):
        np.testing.assert_allclose(a.matrix, b.matrix)


def test_a_repeated_turn_about_the_vertical_keeps_one_grasp_and_its_region(scorer):
    scene = sensor_scene(extents=BOX, n=4000, noise=0.001)
    up = screw_from_axis_point([0, 0, 1], scene.truth.center)
    one = plan(scene.points, up, PlanOptions(), scorer=scorer)
    seq = plan_sequence(scene.points, [ScrewSegment(up, 0.8)] * 3, scorer=scorer)
    assert seq.sequence is not None
    assert seq.sequence.single_grasp and seq.sequence.regrasps == 0 and len(seq.sequence.grasps) == 1
    np.testing.assert_array_equal(seq.region_indices, one.region_indices)
    assert [s.scorer for s in seq.sequence.segments] == ["network"] * 3


def test_the_regrasps_are_the_fewest_the_segments_regions_allow():
    """Pivots about opposite bottom edges want opposite ends of the box: the oracle splits by brute force.

    Zero turns keep the object where it is, so each segment's region is that of a plan of its screw
    alone (the exact SOCP's, every cell solved): the oracle does not use the sequence code.
    """
    scene = sensor_scene(extents=BOX, n=4000, noise=0.0005)
    box = OrientedBox(scene.truth.center, scene.truth.rotation, scene.truth.extents)
    edges = [pivot_edge(box, face) for face in (0, 1, 0, 0, 1)]
    opts = PlanOptions(scorer="socp", rerank=0)
    regions = []
    for e in edges:
        single = plan(scene.points, e.screw, PlanOptions(scorer="socp", rerank=0, env_contacts=e.env))
        grid = single.grid
        best = grid.score[grid.occupied].max()
        regions.append(grid.occupied & (grid.score >= opts.threshold * best))
    seq = plan_sequence(scene.points, [ScrewSegment(e.screw, 0.0, e.env) for e in edges], opts)
    assert seq.sequence is not None
    expected = fewest_runs(regions)
    assert expected >= 2  # the case is one where a regrasp is needed
    assert seq.sequence.regrasps == expected - 1
    assert [s.region_cells for s in seq.sequence.segments] == [int(r.sum()) for r in regions]
    for g in seq.sequence.grasps:  # each grasp's cells lie in every region it serves
        assert g.region_cells == int(np.logical_and.reduce(regions[g.first : g.last + 1]).sum())
        assert g.poses


def test_the_object_is_set_down_where_its_run_left_it(scorer):
    scene = sensor_scene(extents=BOX, n=4000, noise=0.0005)
    box = OrientedBox(scene.truth.center, scene.truth.rotation, scene.truth.extents)
    pivots = [pivot_edge(box, 0), pivot_edge(box, 1)]
    seq = plan_sequence(scene.points, [ScrewSegment(p.screw, 0.3, p.env) for p in pivots], scorer=scorer)
    assert seq.sequence is not None
    motions = segment_motions([ScrewSegment(p.screw, 0.3) for p in pivots])
    for g in seq.sequence.grasps:
        np.testing.assert_allclose(g.object_pose, motions[g.first] @ seq.object_frame, atol=1e-12)
        if g.set_down_pose is not None:
            np.testing.assert_allclose(g.set_down_pose, motions[g.last + 1] @ seq.object_frame, atol=1e-12)
    # the tilted second segment is outside the network's envelope, and says so
    assert seq.sequence.segments[1].scorer == "socp" and "gravity" in (seq.sequence.segments[1].scorer_reason or "")


def test_bad_sequences_are_refused():
    scene = sensor_scene(extents=BOX, n=2000)
    with pytest.raises(InvalidInputError) as info:
        plan_sequence(scene.points, [])
    assert info.value.field == "screws"
    with pytest.raises(InvalidInputError) as info:
        plan_sequence(scene.points, [ScrewSegment(scene.truth.screw, float("nan"))])
    assert info.value.field == "screws"
    with pytest.raises(InvalidInputError) as info:
        plan_sequence(scene.points, [ScrewSegment(scene.truth.screw, 0.3)], PlanOptions(env_contacts=scene.truth.env))
    assert info.value.field == "env_contacts"


def test_a_run_without_a_pose_is_shortened_from_its_end():
    regions = [[np.ones((2, 3), dtype=bool)] for _ in range(4)]  # one grasp could serve all four
    assert grasp_runs(regions) == [(0, 3)]
    no_long = {(0, 3), (0, 2)}  # the hand reaches no common cell of these runs
    assert grasp_runs(regions, lambda a, b: (a, b) not in no_long) == [(0, 1), (2, 3)]
    assert grasp_runs(regions, lambda a, b: a == b) == [(0, 0), (1, 1), (2, 2), (3, 3)]


def test_a_pour_and_return_widens_its_shared_cells_before_it_regrasps(scorer, monkeypatch):
    """A juice box poured about its long axis and back, each turn scored at its start alone: at the
    plan's threshold the two segments share cells only by the table, where the hand cannot go; half
    of each segment's best is enough for one grasp, so the planner keeps one instead of setting the
    box down on its side."""
    import service.planner.sequence as sequence

    monkeypatch.setattr(sequence, "TURN_STEP", math.inf)  # no samples along the turns

    ext = (0.063, 0.04, 0.105)
    scene = sensor_scene(extents=ext, n=6000, noise=0.001, seed=0)
    pour = screw_from_axis_point([1, 0, 0], scene.truth.center + np.array([0.0, 0.0, ext[2] / 2 + 0.02]))
    segments = [ScrewSegment(pour, np.pi / 2), ScrewSegment(pour, -np.pi / 2)]
    cuts = sequence.JOIN_CUTS
    monkeypatch.setattr(sequence, "JOIN_CUTS", ())
    strict = plan_sequence(scene.points, segments, scorer=scorer)
    assert strict.sequence is not None and strict.sequence.regrasps == 1  # the case needs the widening
    monkeypatch.setattr(sequence, "JOIN_CUTS", cuts)
    seq = plan_sequence(scene.points, segments, scorer=scorer)
    assert seq.sequence is not None and seq.sequence.single_grasp and seq.sequence.regrasps == 0
    grasp = seq.sequence.grasps[0]
    assert (grasp.first, grasp.last) == (0, 1) and grasp.poses
    # Every pose's cell keeps at least half of each segment's best (its joint score), and the
    # widening was needed: some pose lies below the plan's threshold.
    scores = [p.score for p in seq.poses]
    assert min(scores) >= sequence.JOIN_CUTS[-1] - 1e-12 and min(scores) < PlanOptions().threshold


def test_a_turn_is_sampled_every_thirty_degrees_and_at_its_end():
    up = np.array([0.0, 0.0, 1.0])
    pour = screw_from_axis_point([1, 0, 0], [0, 0, 0.3])
    turns = turn_motions(ScrewSegment(pour, np.pi / 2), np.eye(4), up)
    assert [a for a, _ in turns] == pytest.approx(np.radians([0, 30, 60, 90]))
    # by hand: a quarter turn about x through (0, 0, 0.3) takes the origin to (0, 0.3, 0.3)
    np.testing.assert_allclose(turns[-1][1] @ [0, 0, 0, 1], [0, 0.3, 0.3, 1], atol=1e-12)
    assert [a for a, _ in turn_motions(ScrewSegment(pour, np.radians(100)), np.eye(4), up)] == pytest.approx(
        np.radians([0, 25, 50, 75, 100])
    )
    assert [a for a, _ in turn_motions(ScrewSegment(pour, -np.pi / 4), np.eye(4), up)] == pytest.approx(
        np.radians([0, -22.5, -45])
    )
    # a later segment starts where the earlier ones left the object; a turn about the vertical is not sampled
    before = screw_motion(screw_from_axis_point([0, 1, 0], [0, 0, 0]), 0.4)
    (start, at), *rest = turn_motions(ScrewSegment(pour, 0.3), before, up)
    assert start == 0.0 and len(rest) == 1
    np.testing.assert_allclose(at, before)
    np.testing.assert_allclose(rest[0][1], before @ screw_motion(pour, 0.3), atol=1e-12)
    spin = ScrewSegment(screw_from_axis_point([0, 0, 1], [0.5, 0, 0]), np.pi)
    assert [a for a, _ in turn_motions(spin, np.eye(4), up)] == [0.0]


def _least_eta(pose, result, pour, com, mass, thetas, direction=None):
    """The cvxpy reference at ``pose``'s contacts in its pair's {O}, gravity turned by hand at each angle.

    ``direction``: the task direction in the request frame (default ``pour.l``).
    """
    to_o = invert(result.contact_faces[pose.faces].frame.transform())
    rot = to_o[:3, :3]
    local = transform_points(to_o, pose.contacts)
    side = np.sign(local[1, 1] - local[0, 1])  # the pads press along +-y of {O}
    n = np.array([[0.0, side, 0.0], [0.0, -side, 0.0]])
    etas = []
    for theta in thetas:
        turned = Rotation.from_rotvec(np.asarray(pour.l) * theta).as_matrix()
        params = MetricParams(
            mass=mass,
            gravity=tuple(rot @ turned.T @ np.array([0.0, 0.0, -9.81])),  # R_O^T R^T g
            com=tuple(transform_points(to_o, np.asarray([com]))[0]),
        )
        task = rot @ np.asarray(pour.l if direction is None else direction)
        result_k = solve_reference(make_instance(local[0], n[0], local[1], n[1], task), params)
        etas.append(result_k.eta if result_k.eta is not None else -np.inf)
    return min(etas)


def test_a_heavy_pour_is_planned_for_the_hardest_point_of_its_turn(scorer):
    """A tall 1 kg carton whose contents sit 8 cm above its centre, poured a quarter turn about its long axis.

    (1.2 kg until 2026-12-22: with the Panda's fingers 36 mm long in front of the palm, not 45, the
    top grasp reaches less far down, and no pose holds 1.2 kg through the turn; at 1 kg the first
    holds it, eta 0.027 N m at its least.)

    At the start gravity has no moment about the pour axis; half way round it has. Scored at its
    start alone, the plan's first pose cannot hold the pour at 30-90 degrees (negative eta, the
    reference solver with gravity turned by hand); scored along the turn, its first pose can, and
    carries the least eta of the turn.
    """
    ext = (0.10, 0.05, 0.25)
    scene = sensor_scene(extents=ext, n=4000, noise=0.001)
    centre = scene.truth.center
    pour = screw_from_axis_point(scene.truth.rotation[:, 0], centre + np.array([0.0, 0.0, ext[2] / 2 + 0.02]))
    com = centre + np.array([0.0, 0.0, 0.08])
    opts = PlanOptions(load=TaskLoad(mass=1.0, com=tuple(com)))
    start_only = plan(scene.points, pour, opts, scorer=scorer)
    along = plan_sequence(scene.points, [ScrewSegment(pour, np.pi / 2)], opts, scorer=scorer)
    assert along.sequence is not None and along.poses
    segment = along.sequence.segments[0]
    assert segment.scorer == "socp" and "0, 30, 60, 90 degrees" in (segment.scorer_reason or "")
    thetas = np.radians([0, 30, 60, 90])
    assert segment.turn_angles == pytest.approx(thetas)
    first = along.poses[0]
    least = _least_eta(first, along, pour, com, 1.0, thetas)
    assert first.eta == pytest.approx(least, abs=2e-4)
    assert least > 0.0
    assert _least_eta(start_only.poses[0], start_only, pour, com, 1.0, thetas) < 0.0


def test_a_turn_the_other_way_asks_the_grasp_for_the_moment_the_other_way(scorer):
    """The heavy pour above, poured the other way: -90 degrees about the same screw.

    The object turns about ``-l``, so the SOCP's task direction is ``-l`` (DESIGN.md §4's
    ``eta l``, ``l`` the way the grasp turns it): the segment plans as +90 degrees about
    ``(-l, -m)``, the same motion written the other way, pose for pose; its first pose's eta is
    the reference's least over the turn with the task moment along ``-l`` and gravity turned by
    hand, and it holds the pour (> 0). Scored along ``+l`` (as before this test), the plan's
    first pose held a pour the other way and could not hold this one (eta -0.27 N m along ``-l``).
    """
    ext = (0.10, 0.05, 0.25)
    scene = sensor_scene(extents=ext, n=4000, noise=0.001)
    centre = scene.truth.center
    pour = screw_from_axis_point(scene.truth.rotation[:, 0], centre + np.array([0.0, 0.0, ext[2] / 2 + 0.02]))
    back = screw_from_axis_point(-scene.truth.rotation[:, 0], centre + np.array([0.0, 0.0, ext[2] / 2 + 0.02]))
    com = centre + np.array([0.0, 0.0, 0.08])
    opts = PlanOptions(load=TaskLoad(mass=1.0, com=tuple(com)))
    other_way = plan_sequence(scene.points, [ScrewSegment(pour, -np.pi / 2)], opts, scorer=scorer)
    written_back = plan_sequence(scene.points, [ScrewSegment(back, np.pi / 2)], opts, scorer=scorer)
    assert other_way.poses and len(other_way.poses) == len(written_back.poses)
    for a, b in zip(other_way.poses, written_back.poses, strict=True):
        np.testing.assert_array_equal(a.matrix, b.matrix)
        assert a.eta == b.eta
    thetas = np.radians([0, -30, -60, -90])
    first = other_way.poses[0]
    least = _least_eta(first, other_way, pour, com, 1.0, thetas, direction=-np.asarray(pour.l))
    assert first.eta == pytest.approx(least, abs=2e-4)
    assert least > 0.0
    # the oracle tells the two directions apart at this grasp: the moment along +l is not the one asked
    assert abs(_least_eta(first, other_way, pour, com, 1.0, thetas) - least) > 0.05


def test_the_hand_drives_a_turn_its_loads_resist_and_brakes_one_they_drive():
    """Worked by hand: 1 kg at {O}'s origin, gravity -z, a turn about x through (0, 0.1, 0).

    Gravity's moment about that axis is ``(c - q) x M g = (0, -0.1, 0) x (0, 0, -9.81) =
    (0.981, 0, 0)`` N m: it turns the object about +x by itself. Turned +theta about +x, the hand
    brakes (its moment along -x); turned -theta, the hand drives against it (again along -x). With
    the axis through (0, 0, 0.1), straight above the centre of mass, gravity has no moment about
    it and the hand's moment is the way the object turns.
    """
    params = MetricParams(mass=1.0)
    beside = screw_from_axis_point([1, 0, 0], [0, 0.1, 0])
    above = screw_from_axis_point([1, 0, 0], [0, 0, 0.1])
    for angle in (0.5, -0.5):
        np.testing.assert_allclose(hand_screw(beside, angle, params).l, [-1, 0, 0])
        np.testing.assert_allclose(hand_screw(beside, angle, params).m, -np.asarray(beside.m))
    np.testing.assert_allclose(hand_screw(above, 0.5, params).l, [1, 0, 0])
    np.testing.assert_allclose(hand_screw(above, -0.5, params).l, [-1, 0, 0])
    np.testing.assert_allclose(hand_screw(above, 0.0, params).l, [1, 0, 0])
    # a load torque that resists a turn about the vertical (a stiff cap): the hand drives it either way
    vertical = screw_from_axis_point([0, 0, 1], [0, 0, 0])
    for angle in (1.0, -1.0):
        cap = MetricParams(mass=1.0, external_torque=(0.0, 0.0, -np.sign(angle) * 0.5))
        np.testing.assert_allclose(hand_screw(vertical, angle, cap).l, [0, 0, np.sign(angle)])
