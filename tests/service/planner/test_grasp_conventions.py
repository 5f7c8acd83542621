"""Grasps in GraspGen's, AnyGrasp's (graspnetAPI), Contact-GraspNet's and GPD's conventions, to and from our TCP.

Each worked example builds a grasp the way that project's own code does and places its fingers with
that project's own gripper model (file and numbers named in the comments); the expected TCP
position and axes are computed by hand from those numbers, never through the module under test.
GraspGen's 2F-85 ``depth`` agreeing with ``ROBOTIQ_2F_85.tcp_offset`` to 0.1 mm is held by
tests/service/planner/test_gripper_catalogue.py
(``test_graspgens_yaml_imports_and_agrees_with_the_description_read_off_robotiqs``); the 400-line
limit on the module by tests/test_layers.py.
"""

from dataclasses import replace
from typing import get_args

import numpy as np
import pytest
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from screwmetric.errors import InvalidInputError
from service.planner.grasp_conventions import (
    GRASP_CONVENTIONS,
    GraspConvention,
    convention_from_tcp,
    tcp_from_convention,
)
from service.planner.gripper import PANDA, Gripper
from service.planner.gripper_catalogue import GRIPPERS, ROBOTIQ_2F_85

#: Each convention's (approach, closing) axis indices in its own rotation matrix.
AXES = {"screwgrasp": (2, 1), "graspgen": (2, 0), "anygrasp": (0, 1), "contact_graspnet": (2, 0), "gpd": (0, 1)}


def pose(columns: ArrayLike, translation: ArrayLike) -> NDArray[np.float64]:
    t = np.eye(4)
    t[:3, :3] = np.array(columns, dtype=float).T  # the rows given are the rotation's columns
    t[:3, 3] = translation
    return t


def random_poses(rng: np.random.Generator, k: int) -> NDArray[np.float64]:
    t = np.tile(np.eye(4), (k, 1, 1))
    t[:, :3, :3] = Rotation.random(k, random_state=rng).as_matrix()
    t[:, :3, 3] = rng.uniform(-2.0, 2.0, (k, 3))
    return t


def assert_tcp(
    t: NDArray[np.float64], position: ArrayLike, x: ArrayLike, y: ArrayLike, z: ArrayLike, atol: float = 1e-12
) -> None:
    np.testing.assert_allclose(t[:3, 3], np.asarray(position, dtype=float), atol=atol)
    np.testing.assert_allclose(t[:3, :3], np.array([x, y, z], dtype=float).T, atol=1e-12)
    np.testing.assert_array_equal(t[3], [0.0, 0.0, 0.0, 1.0])


def test_the_names_are_the_literals_in_order():
    assert get_args(GraspConvention) == GRASP_CONVENTIONS
    assert GRASP_CONVENTIONS == ("screwgrasp", "graspgen", "anygrasp", "contact_graspnet", "gpd")


def test_screwgrasp_is_the_identity():
    t = random_poses(np.random.default_rng(0), 5)
    for g in GRIPPERS.values():
        np.testing.assert_array_equal(tcp_from_convention(t, "screwgrasp", g), t)
        np.testing.assert_array_equal(convention_from_tcp(t, "screwgrasp", g), t)


def test_graspgen_build_6d_grasp_on_the_2f_85_lands_between_its_yaml_contact_points():
    # NVlabs/GraspGen grasp_gen/models/action_decoder.py build_6d_grasp: R = [b, a x b, a],
    # t = c - depth a + (w/2) b (symmetric hand), depth = 0.130324 (2F-85, the z of both contact
    # points in config/grippers/robotiq_2f_85.yaml). A top-down grasp: a = (0, 0, -1), b = (1, 0, 0),
    # a x b = (0*0 - (-1)*0, (-1)*1 - 0*0, 0) = (0, -1, 0); contact c = (0.3, 0.1, 0.05), w = 0.06:
    # t = (0.3, 0.1, 0.05) + (0, 0, 0.130324) + (0.03, 0, 0) = (0.33, 0.1, 0.180324).
    g = pose([(1, 0, 0), (0, -1, 0), (0, 0, -1)], (0.33, 0.1, 0.180324))
    # Our TCP should be the grasp centre c + (w/2) b = (0.33, 0.1, 0.05); z = a, y = b,
    # x = y x z = (1, 0, 0) x (0, 0, -1) = (0*(-1) - 0*0, 0*0 - 1*(-1), 0) = (0, 1, 0).
    # With GraspGen's own depth as the hand's tcp_offset it is exact:
    hand = replace(ROBOTIQ_2F_85, tcp_offset=0.130324, palm_height=0.130324 - ROBOTIQ_2F_85.finger_depth)
    assert_tcp(tcp_from_convention(g, "graspgen", hand), (0.33, 0.1, 0.05), (0, 1, 0), (1, 0, 0), (0, 0, -1))
    # With the shipped 2F-85 (tcp_offset 0.1303, read off Robotiq's URDF) it is 0.024 mm short:
    t = tcp_from_convention(g, "graspgen", ROBOTIQ_2F_85)
    assert_tcp(t, (0.33, 0.1, 0.05), (0, 1, 0), (1, 0, 0), (0, 0, -1), atol=1e-4)
    # The YAML's contact points (+-0.0461807, -+3.6775e-5, 0.130324) in GraspGen's frame: their
    # midpoint is the TCP, and the line between them is our closing axis y.
    contacts = np.array([[0.0461807407, -3.6774969e-5, 0.130324], [-0.0461807407, 3.6774969e-5, 0.130324]])
    world = contacts @ g[:3, :3].T + g[:3, 3]
    np.testing.assert_allclose(world.mean(axis=0), t[:3, 3], atol=1e-4)
    chord = (world[0] - world[1]) / np.linalg.norm(world[0] - world[1])
    assert abs(chord @ t[:3, 1]) > 1.0 - 1e-6


def test_contact_graspnet_build_6d_grasp_and_its_panda_finger_coordinates():
    # NVlabs/contact_graspnet contact_graspnet/contact_graspnet.py build_6d_grasp: R = [b, a x b, a],
    # t = c + (w/2) b - 0.1034 a. A side grasp: a = (1, 0, 0), b = (0, 0, 1),
    # a x b = (0*1 - 0*0, 0*0 - 1*1, 1*0 - 0*0) = (0, -1, 0); c = (0.5, -0.2, 0.1), w = 0.04:
    # t = (0.5, -0.2, 0.1) + (0, 0, 0.02) - (0.1034, 0, 0) = (0.3966, -0.2, 0.12).
    g = pose([(0, 0, 1), (0, -1, 0), (1, 0, 0)], (0.3966, -0.2, 0.12))
    t = tcp_from_convention(g, "contact_graspnet", PANDA)
    # TCP = grasp centre c + (w/2) b = (0.5, -0.2, 0.12); z = a = (1, 0, 0), y = b = (0, 0, 1),
    # x = y x z = (0*0 - 1*0, 1*1 - 0*0, 0*0 - 0*1) = (0, 1, 0).
    assert_tcp(t, (0.5, -0.2, 0.12), (0, 1, 0), (0, 0, 1), (1, 0, 0))
    # gripper_control_points/panda_gripper_coords.yml: gripper_left_center_flat (0.0399, 0, 0.1034)
    # and gripper_left_tip_flat (0.0399, 0, 0.112204), in Contact-GraspNet's frame:
    # centre -> t + 0.0399 b + 0.1034 a = (0.5, -0.2, 0.1599) = TCP + 0.0399 y;
    # tip -> t + 0.0399 b + 0.112204 a = (0.508804, -0.2, 0.1599) = TCP + 0.0399 y + 0.008804 z.
    pad = np.array([[0.0399, 0, 0.1034], [0.0399, 0, 0.112204]]) @ g[:3, :3].T + g[:3, 3]
    np.testing.assert_allclose(pad, [[0.5, -0.2, 0.1599], [0.508804, -0.2, 0.1599]], atol=1e-12)
    np.testing.assert_allclose(pad[0], t[:3, 3] + 0.0399 * t[:3, 1], atol=1e-12)
    # Their Panda's tips are 0.0088 m past the TCP; ours (finger_tip) 0.009 m: the same hand.
    np.testing.assert_allclose(pad[1], t[:3, 3] + 0.0399 * t[:3, 1] + PANDA.finger_tip * t[:3, 2], atol=3e-4)


def test_anygrasp_puts_our_fingertips_where_graspnetapis_gripper_model_has_them():
    # graspnetAPI graspnetAPI/utils/rotation.py batch_viewpoint_params_to_matrix(towards, angle):
    # x = towards; y = (-x1, x0, 0) or (0, 1, 0) when that is zero; z = x x y; R = [x y z] Rx(angle).
    # towards (0, 0, 1), angle pi/2: x = (0, 0, 1), y0 = (0, 1, 0), z0 = (0*0 - 1*1, 1*0 - 0*0, 0) =
    # (-1, 0, 0); Rx(pi/2) columns (1, 0, 0), (0, 0, 1), (0, -1, 0) give columns
    # x, z0, -y0 = (0, 0, 1), (-1, 0, 0), (0, -1, 0).
    t_g, d, w = np.array([0.02, -0.01, 0.6]), 0.03, 0.05
    g = pose([(0, 0, 1), (-1, 0, 0), (0, -1, 0)], t_g)
    # graspnetAPI/utils/utils.py plot_gripper_pro_max: each finger's inner face runs over
    # x in [-depth_base, depth] = [-0.02, 0.03] at y = -+w/2: fingertips' centre t + d x =
    # (0.02, -0.01, 0.63), the inner tip corners t + d x -+ (w/2) y = (0.02 +- 0.025, -0.01, 0.63).
    tips = np.array([[0.045, -0.01, 0.63], [-0.005, -0.01, 0.63]])
    for hand in (PANDA, ROBOTIQ_2F_85):
        t = tcp_from_convention(g, "anygrasp", hand, depth=d)
        # Our fingertips, finger_tip past the TCP, are theirs: TCP = t + (d - finger_tip) x;
        # z = x_g = (0, 0, 1), y = y_g = (-1, 0, 0), x = y x z = (0*1 - 0*0, 0*0 - (-1)*1, 0) = (0, 1, 0).
        assert_tcp(t, (0.02, -0.01, 0.63 - hand.finger_tip), (0, 1, 0), (-1, 0, 0), (0, 0, 1))
        ours = t[:3, 3] + hand.finger_tip * t[:3, 2] + np.outer([-1, 1], 0.5 * w * t[:3, 1])
        np.testing.assert_allclose(ours, tips, atol=1e-12)
    # Without a depth, graspnetAPI's default 0.02 (graspnetAPI/grasp.py RectGrasp.to_grasp):
    t = tcp_from_convention(g, "anygrasp", PANDA)
    np.testing.assert_allclose(t[:3, 3], (0.02, -0.01, 0.6 + 0.02 - PANDA.finger_tip), atol=1e-12)


def test_gpd_position_is_the_hands_bottom_and_its_fingertips_are_ours():
    # atenpas/gpd src/gpd/candidate/finger_hand.cpp evaluateFingers: top = bite (fingertip),
    # bottom = bite - hand_depth (hand base); hand.cpp calculateGraspPositions: position =
    # sample + frame (bottom, centre, 0); frame columns [approach, binormal, axis], the fingers
    # spaced along the binormal. cfg/hand_geometry.cfg: hand_depth 0.06, init_bite 0.01 ->
    # bottom -0.05, top 0.01. sample s = (0.1, 0.2, 0.3), lateral centre 0.005, approach
    # (0, 0, -1), binormal (0, 1, 0), axis = approach x binormal = (0*0 - (-1)*1, (-1)*0 - 0*0, 0) = (1, 0, 0):
    # position = s - 0.05 (0, 0, -1) + 0.005 (0, 1, 0) = (0.1, 0.205, 0.35);
    # fingertips' centre = s + 0.01 (0, 0, -1) + 0.005 (0, 1, 0) = (0.1, 0.205, 0.29).
    g = pose([(0, 0, -1), (0, 1, 0), (1, 0, 0)], (0.1, 0.205, 0.35))
    hand = Gripper(name="gpd_default_hand", finger_depth=0.05, finger_tip=0.01)  # hand_depth 0.06
    t = tcp_from_convention(g, "gpd", hand)
    # TCP = position + finger_depth approach = (0.1, 0.205, 0.30), tips 0.01 further = (0.1, 0.205, 0.29);
    # z = approach, y = binormal, x = y x z = (1*(-1) - 0*0, 0*0 - 0*(-1), 0) = (-1, 0, 0).
    assert_tcp(t, (0.1, 0.205, 0.30), (-1, 0, 0), (0, 1, 0), (0, 0, -1))
    np.testing.assert_allclose(t[:3, 3] + hand.finger_tip * t[:3, 2], (0.1, 0.205, 0.29), atol=1e-12)
    # The Panda: palm face 0.036 m behind the TCP: TCP = (0.1, 0.205, 0.35 - 0.036).
    np.testing.assert_allclose(tcp_from_convention(g, "gpd", PANDA)[:3, 3], (0.1, 0.205, 0.314), atol=1e-12)


@pytest.mark.parametrize("convention", GRASP_CONVENTIONS)
@pytest.mark.parametrize("gripper", list(GRIPPERS.values()), ids=list(GRIPPERS))
def test_round_trips_are_exact_and_the_axes_map_approach_to_z_and_closing_to_y(convention, gripper):
    rng = np.random.default_rng(len(convention) + int(gripper.tcp_offset * 1e4))
    tcp = random_poses(rng, 64)
    depth = rng.uniform(0.01, 0.04, 64) if convention == "anygrasp" else None
    g = convention_from_tcp(tcp, convention, gripper, depth=depth)
    back = tcp_from_convention(g, convention, gripper, depth=depth)
    np.testing.assert_allclose(back, tcp, rtol=0, atol=1e-12)
    np.testing.assert_allclose(convention_from_tcp(back, convention, gripper, depth=depth), g, rtol=0, atol=1e-12)
    approach, closing = AXES[convention]
    np.testing.assert_array_equal(tcp[:, :3, 2], g[:, :3, approach])
    np.testing.assert_array_equal(tcp[:, :3, 1], g[:, :3, closing])
    assert np.allclose(np.linalg.det(g[:, :3, :3]), 1.0)
    # The origins differ along the approach only.
    shift = np.einsum("kij,ki->kj", tcp[:, :3, :3], tcp[:, :3, 3] - g[:, :3, 3])
    np.testing.assert_allclose(shift[:, :2], 0.0, atol=1e-12)


def test_one_pose_in_one_pose_out_and_the_input_is_left_alone():
    g = random_poses(np.random.default_rng(3), 1)
    kept = g.copy()
    one = tcp_from_convention(g[0], "graspgen", PANDA)
    assert one.shape == (4, 4)
    np.testing.assert_array_equal(one, tcp_from_convention(g, "graspgen", PANDA)[0])
    np.testing.assert_array_equal(g, kept)
    assert tcp_from_convention(np.zeros((0, 4, 4)), "gpd", PANDA).shape == (0, 4, 4)
    two = np.stack([g[0], g[0]])
    t = tcp_from_convention(two, "anygrasp", PANDA, depth=[0.01, 0.04])
    np.testing.assert_allclose(np.linalg.norm(t[1, :3, 3] - t[0, :3, 3]), 0.03, atol=1e-12)


def test_an_unknown_convention_names_the_known_ones():
    for name in ("GraspGen", "graspnet", "", None):
        with pytest.raises(InvalidInputError) as info:
            tcp_from_convention(np.eye(4), name, PANDA)  # type: ignore[arg-type]
        assert info.value.field == "convention"
        assert all(known in info.value.message for known in GRASP_CONVENTIONS)
    with pytest.raises(InvalidInputError) as info:
        convention_from_tcp(np.eye(4), "m2t2", PANDA)
    assert info.value.field == "convention"


def _bad_poses() -> dict[str, ArrayLike]:
    good = random_poses(np.random.default_rng(4), 3)
    nan, scaled, mirrored, skewed, row = (good.copy() for _ in range(5))
    nan[1, 0, 3] = np.nan
    scaled[2, :3, :3] *= 1.001
    mirrored[0, :3, 0] *= -1.0  # det = -1
    skewed[1, :3, 1] += 1e-4 * skewed[1, :3, 0]
    row[2, 3, 0] = 0.5
    return {
        "shape (3, 4)": np.eye(4)[:3],
        "shape (2, 3, 3)": np.zeros((2, 3, 3)),
        "flat": np.zeros(16),
        "not numbers": [["a"] * 4] * 4,
        "nan translation": nan,
        "inf rotation": np.where(np.eye(4, dtype=bool), np.inf, 0.0),
        "scaled": scaled,
        "reflection": mirrored,
        "not orthogonal": skewed,
        "bottom row": row,
    }


@pytest.mark.parametrize("case", list(_bad_poses()))
def test_poses_that_are_not_rigid_transforms_are_refused(case):
    poses = _bad_poses()[case]
    for call in (tcp_from_convention, convention_from_tcp):
        with pytest.raises(InvalidInputError) as info:
            call(poses, "contact_graspnet", PANDA)
        assert info.value.field == "grasps"


def test_a_bad_or_unexpected_depth_is_refused():
    g = random_poses(np.random.default_rng(5), 3)
    for depth in ([0.01, 0.02], [[0.01]], [0.01, np.nan, 0.02], "deep"):
        with pytest.raises(InvalidInputError) as info:
            tcp_from_convention(g, "anygrasp", PANDA, depth=depth)
        assert info.value.field == "depth"
    for convention in ("screwgrasp", "graspgen", "contact_graspnet", "gpd"):
        with pytest.raises(InvalidInputError) as info:
            convention_from_tcp(g, convention, PANDA, depth=0.02)
        assert info.value.field == "depth" and "anygrasp" in info.value.message
