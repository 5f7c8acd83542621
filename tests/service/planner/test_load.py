"""The object's mass, centre of mass and a task load in a plan (issue #14, item 3's metric side).

Oracles: the load carried into {O} by hand; the cvxpy reference SOCP at each pose's contacts; and
the moment balance, in which a resisting torque ``-tau_r l`` lowers every grasp's eta by exactly
``tau_r`` and so changes no rank.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from screwmetric.errors import InvalidInputError
from screwmetric.geometry.se3 import transform_points
from screwmetric.geometry.synthetic import sensor_scene
from screwmetric.socp.problem import MetricParams, make_instance
from screwmetric.socp.reference import solve_reference
from service.planner.pipeline import plan
from service.planner.task import TaskLoad
from service.planner.types import PlanOptions

BOX = (0.16, 0.06, 0.21)


def test_the_load_in_the_object_frame_by_hand():
    # {O} is the request frame turned 90 degrees about z and moved by (1, 0, 0): x_O = R x + t
    to_object = np.array([[0.0, 1.0, 0.0, 1.0], [-1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    load = TaskLoad(mass=1.5, com=(0.0, 0.1, 0.0), force=(2.0, 0.0, 0.0), point=(0.0, 0.0, 0.3), torque=(0, 0, 0.5))
    params = load.in_object(to_object, np.zeros(3), MetricParams())
    assert params.mass == 1.5
    np.testing.assert_allclose(params.com, [1.1, 0.0, 0.0])  # R (0, 0.1, 0) + t
    np.testing.assert_allclose(params.external_force, [0.0, -2.0, 0.0])  # R (2, 0, 0)
    # the force acts at p_O = R (0, 0, 0.3) + t = (1, 0, 0.3): tau_O = p_O x F_O + R tau
    np.testing.assert_allclose(
        params.external_torque, np.cross([1.0, 0.0, 0.3], [0.0, -2.0, 0.0]) + np.array([0, 0, 0.5])
    )
    # without com and point: the box centre, and the force acts there
    plain = TaskLoad(force=(0.0, 0.0, -3.0)).in_object(np.eye(4), np.array([0.1, 0.0, 0.0]), MetricParams())
    np.testing.assert_allclose(plain.com, [0.1, 0.0, 0.0])
    np.testing.assert_allclose(plain.external_torque, np.cross([0.1, 0.0, 0.0], [0.0, 0.0, -3.0]))


def test_a_bad_load_is_refused_naming_the_field():
    for bad in (dict(mass=-1.0), dict(com=(0.0, np.nan, 0.0)), dict(force=(1.0, 2.0))):
        with pytest.raises(InvalidInputError) as info:
            TaskLoad(**bad)
        assert info.value.field == "load"


@pytest.fixture(scope="module")
def pivot():
    return sensor_scene(extents=BOX, n=4000, noise=0.0005)


def test_a_loaded_plan_is_exact_and_its_certificates_are_the_reference_s(pivot, scorer):
    truth = pivot.truth
    load = TaskLoad(
        mass=1.2, com=tuple(truth.center + np.array([0.02, 0.0, -0.03])), torque=tuple(-0.05 * truth.screw.l)
    )
    opts = PlanOptions(env_contacts=truth.env, load=load, certify=True, max_poses=4)
    result = plan(pivot.points, truth.screw, opts, scorer=scorer)
    assert result.scorer == "socp" and result.scorer_reason is not None and "load" in result.scorer_reason
    for pose in result.poses[:4]:
        face = result.contact_faces[pose.faces]
        to_object = np.linalg.inv(face.frame.transform())
        params = load.in_object(to_object, face.frame.center, MetricParams())
        contacts = transform_points(to_object, pose.contacts)
        env = transform_points(to_object, np.array([e.point for e in truth.env]))
        env_n = np.array([e.normal for e in truth.env]) @ to_object[:3, :3].T
        l_o = to_object[:3, :3] @ truth.screw.l
        inst = make_instance(contacts[0], [0, 1, 0], contacts[1], [0, -1, 0], l_o, env, env_n)
        ref = solve_reference(inst, params)
        assert pose.certificate is not None and pose.certificate.eta is not None and ref.eta is not None
        assert pose.certificate.eta == pytest.approx(ref.eta, abs=1e-6)


def test_a_resisting_torque_costs_every_grasp_exactly_itself(pivot):
    """Both plans exact (``scorer="socp"``), one with the load: the same region and poses, etas less 0.2."""
    truth = pivot.truth
    base = PlanOptions(env_contacts=truth.env, certify=True, max_poses=6, scorer="socp")
    resisted = dataclasses.replace(base, load=TaskLoad(torque=tuple(-0.2 * truth.screw.l)))
    a = plan(pivot.points, truth.screw, base)
    b = plan(pivot.points, truth.screw, resisted)
    assert a.scorer == b.scorer == "socp"
    np.testing.assert_array_equal(a.region_indices, b.region_indices)
    assert [p.rank for p in a.poses] == [p.rank for p in b.poses]
    for pa, pb in zip(a.poses, b.poses, strict=True):
        np.testing.assert_allclose(pa.matrix, pb.matrix)
        assert pa.certificate is not None and pb.certificate is not None
        assert pb.certificate.eta == pytest.approx(pa.certificate.eta - 0.2, abs=1e-6)


def test_the_scorer_reason_names_each_load_parameter_once_over_every_face_pair(scorer):
    # A 6 x 5 cm footprint: both pairs of vertical faces fit the hand, each pair with its own {O},
    # where the centre of mass has other coordinates.
    scene = sensor_scene(extents=(0.06, 0.05, 0.15), n=4000, noise=0.0005)
    load = TaskLoad(mass=1.0, com=tuple(scene.truth.center + np.array([0.01, 0.005, -0.02])))
    result = plan(scene.points, scene.truth.screw, PlanOptions(env_contacts=scene.truth.env, load=load), scorer=scorer)
    assert len(result.contact_faces) >= 2
    reason = result.scorer_reason or ""
    assert reason.count("com = ") == 1 and reason.count("mass = ") == 1


def test_a_stronger_grip_is_exact_certified_by_the_reference_and_never_worse(pivot, scorer):
    """``params.f_max`` 60 N (a plan's ``contact``): outside the envelope, so exact; each pose's
    certificate is the cvxpy reference's at 60 N, and at least the reference's at the default 30 N
    at the same contacts (raising the force limit only relaxes the SOCP)."""
    truth = pivot.truth
    strong = MetricParams(f_max=60.0)
    opts = PlanOptions(env_contacts=truth.env, params=strong, certify=True, max_poses=4)
    result = plan(pivot.points, truth.screw, opts, scorer=scorer)
    assert result.scorer == "socp" and "f_max" in (result.scorer_reason or "")
    for pose in result.poses[:4]:
        face = result.contact_faces[pose.faces]
        to_object = np.linalg.inv(face.frame.transform())
        contacts = transform_points(to_object, pose.contacts)
        env = transform_points(to_object, np.array([e.point for e in truth.env]))
        env_n = np.array([e.normal for e in truth.env]) @ to_object[:3, :3].T
        inst = make_instance(
            contacts[0], [0, 1, 0], contacts[1], [0, -1, 0], to_object[:3, :3] @ truth.screw.l, env, env_n
        )
        at_60, at_30 = solve_reference(inst, strong), solve_reference(inst, MetricParams())
        assert pose.certificate is not None and pose.certificate.eta is not None and at_60.eta is not None
        assert pose.certificate.eta == pytest.approx(at_60.eta, abs=1e-6)
        assert at_30.eta is None or at_60.eta >= at_30.eta - 1e-6
