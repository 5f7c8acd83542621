"""The planner: region, poses, collisions, bad input (DESIGN.md sections 2 and 9)."""

import itertools
import time

import numpy as np
import pytest

from screwmetric.errors import (
    DegenerateCloudError,
    InvalidInputError,
    InvalidPointsError,
    InvalidScrewError,
    ObjectTooWideError,
    TooFewPointsError,
)
from screwmetric.geometry import load_cloud, screw_from_axis_point, screw_from_plucker
from screwmetric.geometry.pivot import EnvContact, pivot_task
from screwmetric.geometry.se3 import invert, transform_points, validate_transform
from screwmetric.geometry.synthetic import box_scene
from service.planner.gripper import PANDA, box_corners, hand_boxes, points_in_hand
from service.planner.pipeline import plan
from service.planner.scoring import SocpScorer
from service.planner.types import PlanOptions


def distance_to_line(points, point, direction):
    d = points - point
    return np.linalg.norm(d - np.outer(d @ direction, direction), axis=1)


@pytest.mark.parametrize("scorer_kind", ["network", "socp"])
def test_pivot_region_lies_away_from_the_pivot_edge(scene, scorer, scorer_kind):
    sc = scorer if scorer_kind == "network" else SocpScorer()
    result = plan(scene.points, scene.screw, PlanOptions(env_contacts=scene.env), scorer=sc)
    assert len(result.region_indices) > 0
    dist = distance_to_line(scene.points, scene.edge_mid, scene.screw.l)
    region_dist = dist[result.region_indices]
    assert region_dist.mean() > dist.mean()
    assert region_dist.min() > 0.1  # nothing near the edge: distances on this face run 0 .. 0.26 m
    # The best pose's contacts are far from the edge too (the top of the box, 0.2 m above it).
    best = result.poses[0]
    assert distance_to_line(best.contacts, scene.edge_mid, scene.screw.l).min() > 0.15


def check_pose(pose, points, support_z, gripper=PANDA, noise=0.0):
    t = validate_transform(pose.matrix)  # a proper rigid transform
    np.testing.assert_allclose(t[:3, 3], pose.contacts.mean(axis=0), atol=1e-9)  # TCP between the contacts
    closing = t[:3, 1]
    normal = pose.contacts[1] - pose.contacts[0]
    normal /= np.linalg.norm(normal)
    assert abs(abs(closing @ normal) - 1.0) < 1e-9  # closing axis = the contact-face normal
    np.testing.assert_allclose(t[:3, 2], pose.approach)
    assert pose.width <= gripper.max_opening + 1e-12
    assert np.linalg.norm(pose.contacts[1] - pose.contacts[0]) <= pose.width
    local = transform_points(invert(t), points)
    boxes = hand_boxes(gripper, pose.width)
    # no cloud point inside the hand (but a noisy face's tail within three sigmas of it)
    assert not points_in_hand(local, boxes, margin=-3.0 * noise).any()
    corners = np.concatenate([transform_points(t, box_corners(b)) for b in boxes])
    assert corners[:, 2].min() >= support_z  # the hand stays above the table
    pre = pose.pregrasp_matrix
    np.testing.assert_allclose(pre[:3, :3], t[:3, :3])
    np.testing.assert_allclose(pre[:3, 3], t[:3, 3] - 0.1 * pose.approach, atol=1e-12)
    assert pose.approach[2] < 0.5  # never from below


def test_poses_are_valid_and_collision_free(scene, scorer):
    result = plan(scene.points, scene.screw, PlanOptions(env_contacts=scene.env, max_poses=30), scorer=scorer)
    assert 10 <= len(result.poses) <= 30
    assert [p.rank for p in result.poses] == list(range(1, len(result.poses) + 1))
    # The exact re-rank's poses first, best exact eta first; then the rest by cell score.
    solved = [p.eta for p in result.poses if p.eta is not None]
    rest = [p.score for p in result.poses if p.eta is None]
    assert [p.eta is not None for p in result.poses] == [True] * len(solved) + [False] * len(rest)
    assert all(a >= b - 1e-7 for a, b in itertools.pairwise(solved))  # ties: to solver tolerance
    assert rest == sorted(rest, reverse=True)
    for pose in result.poses:
        check_pose(pose, scene.points, scene.points[:, 2].min())


def test_collision_check_refuses_a_pose_through_the_object(scene, scorer):
    # A cell in the middle of a tall face cannot be reached from above: fingers are 4.5 cm long.
    result = plan(scene.points, scene.screw, PlanOptions(env_contacts=scene.env, max_poses=200), scorer=scorer)
    top_z = scene.points[:, 2].max()
    for pose in result.poses:
        if pose.approach_face == "+z":
            assert top_z - pose.matrix[2, 3] <= PANDA.finger_depth + 1e-9
    # A hand placed in the middle of the box collides.
    inside = np.eye(4)
    inside[:3, :3] = result.poses[0].matrix[:3, :3]
    inside[:3, 3] = scene.center
    local = transform_points(invert(inside), scene.points)
    assert points_in_hand(local, hand_boxes(PANDA, 0.07)).any()


def test_certify_gives_socp_results_at_the_pose_contacts(scene, scorer):
    start = time.perf_counter()
    result = plan(
        scene.points, scene.screw, PlanOptions(env_contacts=scene.env, certify=True, max_poses=5), scorer=scorer
    )
    elapsed_ms = (time.perf_counter() - start) * 1e3
    for pose in result.poses:
        assert pose.certificate is not None and pose.certificate.status.is_feasible
        assert pose.certificate.eta > 0
    # Milliseconds: the stages are disjoint parts of the call, so they add up to no more than its
    # total, itself within the call's wall time; certifying solves one SOCP a pose, none in 10 us.
    stages = {k: v for k, v in result.timing_ms.items() if k != "total"}
    assert sum(stages.values()) <= result.timing_ms["total"] <= elapsed_ms
    assert stages["certify"] >= 0.01 * len(result.poses)


def test_grid_region_and_point_scores(scene, scorer):
    options = PlanOptions(env_contacts=scene.env)
    result = plan(scene.points, scene.screw, options, scorer=scorer)
    (faces,) = result.contact_faces  # only the 6 cm pair fits the 8 cm opening
    assert faces.width == pytest.approx(0.06, abs=2e-3)
    nx, nz = faces.grid_shape
    assert len(result.grid) == (nx - 1) * (nz - 1)
    occupied = [c for c in result.grid if c.occupied]
    best = max(c.score for c in occupied)
    np.testing.assert_allclose(result.region_scores, result.point_scores[result.region_indices])
    assert np.all(result.region_scores >= 0.7 * best - 1e-12)
    outside = np.setdiff1d(np.arange(len(scene.points)), result.region_indices)
    assert np.all(result.point_scores[outside] < 0.7 * best)
    np.testing.assert_allclose(result.region_centroid, scene.points[result.region_indices].mean(axis=0), atol=1e-12)
    assert set(result.timing_ms) >= {"validate", "condition", "box", "faces", "score", "region", "poses", "total"}


def test_random_heuristic_and_threshold(scene, scorer):
    opts = PlanOptions(env_contacts=scene.env, heuristic="random", seed=3)
    result = plan(scene.points, scene.screw, opts, scorer=scorer)
    assert result.poses
    for pose in result.poses:
        check_pose(pose, scene.points, scene.points[:, 2].min())
    loose = plan(scene.points, scene.screw, PlanOptions(env_contacts=scene.env, threshold=0.3), scorer=scorer)
    strict = plan(scene.points, scene.screw, PlanOptions(env_contacts=scene.env, threshold=0.95), scorer=scorer)
    assert len(loose.region_indices) > len(strict.region_indices)


def test_both_face_pairs_are_evaluated_when_both_fit(scorer):
    scene = box_scene(extents=(0.07, 0.05, 0.15))
    result = plan(scene.points, scene.screw, PlanOptions(env_contacts=scene.env), scorer=scorer)
    assert len(result.contact_faces) == 2
    assert {c.faces for c in result.grid} == {0, 1}
    # every cell, pair by pair and ci major, at the middle of its four grid nodes on the jaw plane
    # (y = 0 of its pair's {O}; nodes spaced evenly from -d/2 to d/2 along x and z)
    grid = result.grid
    for k, faces in enumerate(result.contact_faces):
        nx, nz = faces.grid_shape
        mine = grid.faces == k
        np.testing.assert_array_equal(grid.ci[mine], np.arange((nx - 1) * (nz - 1)) // (nz - 1))
        np.testing.assert_array_equal(grid.cj[mine], np.arange((nx - 1) * (nz - 1)) % (nz - 1))
        local = transform_points(invert(faces.frame.transform()), grid.center[mine])
        dx, _, dz = faces.frame.extents
        np.testing.assert_allclose(local[:, 0], -dx / 2 + (grid.ci[mine] + 0.5) * dx / (nx - 1), atol=1e-12)
        np.testing.assert_allclose(local[:, 1], 0.0, atol=1e-12)
        np.testing.assert_allclose(local[:, 2], -dz / 2 + (grid.cj[mine] + 0.5) * dz / (nz - 1), atol=1e-12)
    assert np.flatnonzero(np.diff(grid.faces)).size == 1  # the first pair's cells, then the second's


@pytest.mark.parametrize("name", ["cheezit_cracker_box", "domino_sugar_box"])
def test_real_clouds_plan_with_a_pivot_screw(real_clouds_dir, scorer, name):
    points = load_cloud(real_clouds_dir / f"{name}.ply").points
    task = pivot_task(points)
    result = plan(points, task.screw, PlanOptions(env_contacts=task.env, certify=True), scorer=scorer)
    assert len(result.poses) >= 5
    # The hand may pass through the strays the robust filter dropped (they are not matter): the
    # kept points, those with a score, must stay outside it.
    kept = points[np.isfinite(result.point_scores)]
    assert result.cloud.kept == len(kept) and result.cloud.outliers == len(points) - len(kept)
    for pose in result.poses:
        check_pose(pose, kept, points[:, 2].min(), noise=result.cloud.noise or 0.0)
        assert pose.certificate.status.is_feasible


# --- bad input (DESIGN.md section 9) -----------------------------------------------------------


@pytest.mark.parametrize(
    ("points", "error", "code"),
    [
        (np.zeros((0, 3)), TooFewPointsError, "too_few_points"),
        (np.random.default_rng(0).uniform(size=(49, 3)), TooFewPointsError, "too_few_points"),
        (np.full((100, 3), np.nan), InvalidPointsError, "invalid_points"),
        (np.r_[np.random.default_rng(0).uniform(size=(99, 3)), [[np.inf, 0, 0]]], InvalidPointsError, "invalid_points"),
        (np.zeros((100, 2)), InvalidPointsError, "invalid_points"),
        (np.zeros((100, 3, 1)), InvalidPointsError, "invalid_points"),
        (
            np.c_[np.random.default_rng(0).uniform(size=(100, 2)), np.zeros(100)],
            DegenerateCloudError,
            "degenerate_cloud",
        ),
        (np.outer(np.linspace(0, 1, 100), [1, 2, 3]), DegenerateCloudError, "degenerate_cloud"),
    ],
)
def test_bad_clouds_raise_the_projects_errors(scene, scorer, points, error, code):
    with pytest.raises(error) as info:
        plan(points, scene.screw, scorer=scorer)
    assert info.value.code == code


def test_object_too_wide(scorer):
    scene = box_scene(extents=(0.2, 0.12, 0.2))
    with pytest.raises(ObjectTooWideError) as info:
        plan(scene.points, scene.screw, scorer=scorer)
    assert info.value.code == "object_too_wide"
    narrow = float(info.value.message.split("side is ")[1].split(" m")[0])
    assert narrow == pytest.approx(0.12, abs=1.5e-3)  # the box's true 12 cm side, as measured


@pytest.mark.parametrize(
    "make",
    [
        lambda: screw_from_plucker([0, 0, 0], [0, 0, 0]),
        lambda: screw_from_plucker([0, 0, 1.1], [0, 0, 0]),
        lambda: screw_from_plucker([0, 0, 1], [0, 0, 0.01]),
        lambda: screw_from_axis_point([0, 0, 0], [0, 0, 0]),
    ],
)
def test_bad_screws_raise_invalid_screw(make):
    with pytest.raises(InvalidScrewError):
        make()


def test_bad_options(scene, scorer):
    for kwargs in ({"threshold": 0.0}, {"grid_pitch": 0.0}, {"max_poses": 0}, {"scorer": "magic"}):
        with pytest.raises(InvalidInputError):
            PlanOptions(**kwargs)
    with pytest.raises(InvalidInputError):
        plan(scene.points, scene.screw, PlanOptions(up=(0.0, 0.0, 0.0)), scorer=scorer)
    bad_env = (EnvContact((0.0, 0.0, 0.0), (0.0, 0.0, 2.0)),)
    with pytest.raises(InvalidInputError):
        plan(scene.points, scene.screw, PlanOptions(env_contacts=bad_env), scorer=scorer)


def test_a_plan_past_its_deadline_stops_at_the_end_of_a_stage(scene, scorer):
    import time

    from screwmetric.errors import RequestTimeoutError

    with pytest.raises(RequestTimeoutError, match="'validate' stage"):
        plan(
            scene.points, scene.screw, PlanOptions(env_contacts=scene.env), scorer=scorer, deadline=time.monotonic() - 1
        )
    result = plan(
        scene.points, scene.screw, PlanOptions(env_contacts=scene.env), scorer=scorer, deadline=time.monotonic() + 60
    )
    assert result.poses


def test_a_plan_on_a_request_thread_keeps_to_one_core():
    """The service plans on pool threads that never called torch.set_num_threads; one thread set
    for the process must hold there too (models.registry._follow_process_threads). Without it the
    network's products ran MKL/OpenMP on both cores, whose threads spun between calls: the process
    burned 1.65 CPU seconds per second of planning on this 2-core machine."""
    import threading

    import torch

    from screwmetric.geometry.synthetic import sensor_scene
    from service.planner.pipeline import network_scorer

    scene = sensor_scene(extents=(0.16, 0.06, 0.21), n=20000, noise=0.001, outliers=0.02)
    scorer, options = network_scorer(), PlanOptions(env_contacts=scene.truth.env)
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    ratio: list[float] = []

    def planning() -> None:
        plan(scene.points, scene.truth.screw, options, scorer=scorer)
        cpu, wall = time.process_time(), time.perf_counter()
        for _ in range(30):
            plan(scene.points, scene.truth.screw, options, scorer=scorer)
        ratio.append((time.process_time() - cpu) / (time.perf_counter() - wall))

    try:
        worker = threading.Thread(target=planning)
        worker.start()
        worker.join()
    finally:
        torch.set_num_threads(previous)
    assert ratio[0] < 1.25  # CPU seconds per wall second: one core (1.0), not two
