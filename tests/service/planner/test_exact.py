"""The exact SOCP in the plan (issue #12): the re-rank, and the network's training envelope.

Oracles: the cvxpy reference solver (screwmetric.socp.reference) for the etas the poses carry;
the order the re-rank promises (non-increasing exact eta); FGE@1 cannot fall when the top cell
becomes the best of k cells that include the network's own; the sizes the training data drew
(models.data.chunks.FAMILY_SPECS) for what lies outside the envelope.
"""

import dataclasses
import itertools

import numpy as np
import pytest

from models.data.chunks import FAMILY_SPECS
from models.data.screws import V2_SCREW_FAMILIES
from models.envelope import TrainingEnvelope
from screwmetric.geometry.screw import transform_screw
from screwmetric.geometry.se3 import invert, transform_points
from screwmetric.geometry.synthetic import sensor_scene
from screwmetric.socp.problem import GraspInstance
from screwmetric.socp.reference import solve_reference
from service.planner.fge import fge_trial
from service.planner.pipeline import plan
from service.planner.scoring import NetworkScorer
from service.planner.types import PlanOptions

BOX = (0.16, 0.06, 0.21)


def v2_envelope() -> TrainingEnvelope:
    """v2's envelope, from its families' specs (the oracle: the sizes the data drew)."""
    ranges = [(FAMILY_SPECS[f].extents_low, FAMILY_SPECS[f].extents_high) for f in ("v1", "v2")]
    return TrainingEnvelope.from_box_ranges(ranges, ["pivot", *V2_SCREW_FAMILIES])


@pytest.fixture
def enveloped(scorer) -> NetworkScorer:
    """The test network with v2's envelope, whatever its card says."""
    out = NetworkScorer(scorer.model)
    out.envelope = v2_envelope()
    return out


def reference_eta(result, pose, screw, env):
    """The cvxpy reference's eta at a pose's contacts (pads parallel: inward normals +-y of {O})."""
    to_object = invert(result.contact_faces[pose.faces].frame.transform())
    contacts = transform_points(to_object, pose.contacts)
    normals = np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]])
    l = transform_screw(to_object, screw).l
    env_p = transform_points(to_object, np.array([e.point for e in env]).reshape(-1, 3))
    env_n = np.array([e.normal for e in env]).reshape(-1, 3) @ to_object[:3, :3].T
    return solve_reference(GraspInstance(contacts, normals, l, env_p, env_n)).eta


def test_reranked_poses_carry_the_reference_eta_in_order(scorer):
    scene = sensor_scene(BOX, n=8000, noise=0.001, seed=2)
    opts = PlanOptions(env_contacts=scene.truth.env, rerank=8, max_poses=30)
    result = plan(scene.points, scene.truth.screw, opts, scorer=scorer)
    solved = [p for p in result.poses if p.eta is not None]
    assert solved, "the re-ranked cells gave no pose"
    assert result.poses[0].eta is not None  # a re-ranked cell is tried first
    etas = [p.eta for p in solved]
    assert all(a >= b - 1e-7 for a, b in itertools.pairwise(etas))  # best exact eta first
    first_unsolved = next((i for i, p in enumerate(result.poses) if p.eta is None), len(result.poses))
    assert all(p.eta is None for p in result.poses[first_unsolved:])  # the re-ranked come first
    for pose in solved[:3]:
        assert pose.eta == pytest.approx(reference_eta(result, pose, scene.truth.screw, opts.env_contacts), abs=1e-6)
    assert "rerank" in result.timing_ms


def test_rerank_zero_is_the_network_order(scorer):
    scene = sensor_scene(BOX, n=8000, noise=0.001, seed=2)
    base = PlanOptions(env_contacts=scene.truth.env, rerank=0)
    plain = plan(scene.points, scene.truth.screw, base, scorer=scorer)
    assert all(p.eta is None for p in plain.poses)
    scores = [p.score for p in plain.poses]
    assert scores == sorted(scores, reverse=True)


@pytest.mark.parametrize("seed", [0, 3])
def test_fge_at_1_cannot_fall_with_the_rerank(scorer, seed):
    """The re-ranked top cell is the best of k cells that hold the network's top one."""
    scene = sensor_scene((0.12, 0.05, 0.18), angle=0.3 + seed, n=4000, noise=0.001, seed=seed)
    opts = PlanOptions(env_contacts=scene.truth.env, rerank=0)
    before = fge_trial(scene.points, scene.truth.screw, opts, network=scorer, random_draws=20)
    after = fge_trial(
        scene.points, scene.truth.screw, dataclasses.replace(opts, rerank=16), network=scorer, random_draws=20
    )
    assert after.fge_at_1 >= before.fge_at_1 - 1e-9
    assert after.eta_best_network >= before.eta_best_network - 1e-8


def test_a_thin_box_outside_the_envelope_is_scored_exactly_and_says_why(enveloped):
    scene = sensor_scene((0.089, 0.0127, 0.175), n=6000, noise=0.0005, seed=1)  # a domino box, 12.7 mm
    result = plan(scene.points, scene.truth.screw, PlanOptions(env_contacts=scene.truth.env), scorer=enveloped)
    assert result.scorer == "socp" and result.model == "socp"
    reason = result.scorer_reason or ""
    assert "jaw side" in reason and "20-78 mm" in reason
    assert result.poses and all(p.eta is not None for p in result.poses)  # every cell solved exactly
    etas = [p.eta for p in result.poses]
    assert all(a >= b - 1e-7 for a, b in itertools.pairwise(etas))
    first = result.poses[0]
    assert first.eta == pytest.approx(reference_eta(result, first, scene.truth.screw, scene.truth.env), abs=1e-6)


def test_a_box_inside_the_envelope_keeps_the_network(enveloped):
    scene = sensor_scene(BOX, n=6000, noise=0.001, seed=1)
    result = plan(scene.points, scene.truth.screw, PlanOptions(env_contacts=scene.truth.env), scorer=enveloped)
    assert result.scorer == "network" and result.scorer_reason is None


def test_a_wall_contact_is_outside_the_envelope(enveloped):
    from screwmetric.geometry.pivot import EnvContact

    scene = sensor_scene(BOX, n=6000, noise=0.001, seed=1)
    wall = (EnvContact(tuple(scene.truth.center + np.array([0.0, 0.0, 0.05])), (1.0, 0.0, 0.0)),)
    opts = PlanOptions(env_contacts=scene.truth.env + wall)
    result = plan(scene.points, scene.truth.screw, opts, scorer=enveloped)
    assert result.scorer == "socp" and "environment contacts" in (result.scorer_reason or "")


def test_the_envelope_names_every_side_outside_it():
    env = v2_envelope()
    assert env.extents_low == (0.04, 0.02, 0.04) and env.extents_high == (0.30, 0.078, 0.32)
    assert env.box_violations((0.1, 0.05, 0.1)) == []
    reasons = env.box_violations((0.02, 0.01, 0.4))
    assert len(reasons) == 3
    assert env.axis_violation(0.1) is None and env.axis_violation(0.5) is not None
    assert TrainingEnvelope.from_dict(env.to_dict()) == env


def test_a_load_the_data_never_had_is_scored_exactly_and_named():
    """The network's labels were computed at 0.5 kg and friction 0.1-0.5 (the card's envelope):
    a 2 kg object, or friction 0.8, is outside it; friction 0.35 is inside."""
    from service.planner.pipeline import network_scorer

    shipped = network_scorer()
    assert shipped.envelope is not None and shipped.envelope.mu_range == (0.1, 0.5)
    scene = sensor_scene(BOX, n=6000, noise=0.001, seed=1)
    base = PlanOptions(env_contacts=scene.truth.env)
    heavy = dataclasses.replace(base, params=dataclasses.replace(base.params, mass=2.0))
    result = plan(scene.points, scene.truth.screw, heavy, scorer=shipped)
    assert result.scorer == "socp" and "mass = 2.0 differs" in (result.scorer_reason or "")
    slippery = dataclasses.replace(base, params=dataclasses.replace(base.params, mu=0.8))
    assert "friction mu = 0.800" in (
        plan(scene.points, scene.truth.screw, slippery, scorer=shipped).scorer_reason or ""
    )
    usual = dataclasses.replace(base, params=dataclasses.replace(base.params, mu=0.35))
    assert plan(scene.points, scene.truth.screw, usual, scorer=shipped).scorer == "network"


def test_the_parameter_ranges_come_from_the_families_draws():
    from models.train import training_envelope

    spec = FAMILY_SPECS["v2"]
    env = training_envelope(["v1", "v2"])
    assert env.mu_range == pytest.approx((spec.mu_mean - 4 * spec.mu_std, spec.mu_mean + 4 * spec.mu_std))
    assert dict(env.fixed_params)["mass"] == 0.5 and dict(env.fixed_params)["gravity"] == (0.0, 0.0, -9.81)
    assert TrainingEnvelope.from_dict(env.to_dict()) == env
    assert env.parameter_violations({**dataclasses.asdict(base_params()), "com": (0.0, 0.0, 0.02)})


def base_params():
    from screwmetric.socp.problem import MetricParams

    return MetricParams()


def test_the_rerank_and_the_poses_measure_each_pair_once(scorer, monkeypatch):
    """The re-rank's contacts are the poses' measurement (FacePlan.measured): one pass per face pair.

    That the shared contacts are right is the test above's (each re-ranked pose's eta is the cvxpy
    reference's at the pose's own contacts); this one fails when the poses measure the cells again.
    """
    import service.planner.faces as faces

    calls: list[int] = []  # the pair measured, by its cloud
    measure = faces.contacts_and_slopes

    def counted(face, cells):
        calls.append(id(face.local))
        return measure(face, cells)

    monkeypatch.setattr(faces, "contacts_and_slopes", counted)
    scene = sensor_scene(BOX, n=8000, noise=0.001, seed=2)
    opts = PlanOptions(env_contacts=scene.truth.env, rerank=8, max_poses=30)
    result = plan(scene.points, scene.truth.screw, opts, scorer=scorer)
    assert any(p.eta is not None for p in result.poses)
    assert calls
    assert len(set(calls)) == len(calls)  # no pair measured twice
