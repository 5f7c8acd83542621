"""``POST /v1/score`` over HTTP: the answer's schema, conventions on the wire, and bad input by field."""

import httpx
import numpy as np
import pytest

from screwmetric.geometry.synthetic import sensor_scene
from service.cloud_convert import cloud_to_wire
from service.planner.grasp_conventions import convention_from_tcp
from service.planner.gripper_catalogue import GRIPPERS
from service.score_schemas import ScoreResponse

SCENE = sensor_scene(extents=(0.16, 0.06, 0.21), angle=0.0, origin=(0.5, 0.0, 0.0), n=6000, noise=0.001, seed=4)
TRUTH = SCENE.truth


def top_down(dx):
    T = np.eye(4)
    T[:3, :3] = np.array([[-1.0, 0, 0], [0, 1, 0], [0, 0, -1]])  # x = y x z, y closing, z down
    T[:3, 3] = [0.5 + dx, 0.0, 0.19]
    return T


GRASPS = np.stack([top_down(dx) for dx in (-0.06, -0.02, 0.0, 0.02, 0.06)])


def body(**extra):
    out = {
        "cloud": cloud_to_wire(SCENE.points).model_dump(),
        "screw": {"l": TRUTH.screw.l.tolist(), "m": TRUTH.screw.m.tolist()},
        "env_contacts": [{"point": list(e.point), "normal": list(e.normal)} for e in TRUTH.env],
        "grasps": [{"matrix": g.tolist()} for g in GRASPS],
    }
    return out | extra


def test_score_answers_every_candidate_ranked_with_its_eta(client: httpx.Client):
    r = client.post("/v1/score", json=body())
    assert r.status_code == 200, r.text
    answer = ScoreResponse.model_validate(r.json())
    assert sorted(c.index for c in answer.candidates) == list(range(len(GRASPS)))
    assert [c.rank for c in answer.candidates] == list(range(len(GRASPS)))
    etas = [c.eta for c in answer.candidates if c.eta is not None]
    assert etas == sorted(etas, reverse=True) and len(etas) >= 3
    assert answer.timing_ms["total"] >= answer.timing_ms["contacts"]
    best = answer.candidates[0]
    assert best.score == 1.0 and best.graspable
    # the pose answered is the grasp sent (our convention), its contacts on the box's true faces
    np.testing.assert_allclose(np.asarray(best.pose.matrix), GRASPS[best.index], atol=1e-6)
    np.testing.assert_allclose(np.asarray(best.contacts, dtype=float)[:, 1], [-0.03, 0.03], atol=1.5e-3)


@pytest.mark.parametrize("convention", ["graspgen", "anygrasp", "contact_graspnet", "gpd"])
def test_the_same_grasps_in_any_convention_rank_and_score_alike(client: httpx.Client, convention):
    ours = client.post("/v1/score", json=body()).json()
    theirs_poses = convention_from_tcp(GRASPS, convention, GRIPPERS["franka_panda_hand"])
    grasps = [{"matrix": g.tolist()} for g in theirs_poses]
    r = client.post("/v1/score", json=body(convention=convention, grasps=grasps))
    assert r.status_code == 200, r.text
    theirs = r.json()
    assert theirs["convention"] == convention
    assert [c["index"] for c in theirs["candidates"]] == [c["index"] for c in ours["candidates"]]
    for a, b in zip(theirs["candidates"], ours["candidates"], strict=True):
        np.testing.assert_allclose(a["pose"]["matrix"], b["pose"]["matrix"], atol=1e-6)
        assert (a["eta"] is None) == (b["eta"] is None)
        if a["eta"] is not None:
            assert a["eta"] == pytest.approx(b["eta"], rel=1e-6)


def _matrix_with(transform):
    m = GRASPS[0].copy()
    transform(m)
    return m.tolist()


@pytest.mark.parametrize(
    ("extra", "field"),
    [
        ({"grasps": []}, "grasps"),
        ({"convention": "dexnet"}, "convention"),
        ({"grasps": [{"matrix": _matrix_with(lambda m: m.__setitem__((0, 0), 2.0))}]}, "grasps"),
        ({"grasps": [{"position": [0.5, 0, 0.2]}]}, "grasps"),
        ({"grasps": [{"matrix": GRASPS[0].tolist(), "depth": 0.02}]}, "depth"),
        ({"points": SCENE.points[:100].tolist()}, "points"),  # and cloud: both given
        ({"screw": None}, "screw"),
        ({"gripper": {"name": "robotiq_2f_85", "max_opening": -1}}, "gripper.max_opening"),
    ],
)
def test_bad_score_requests_are_422_naming_the_field_and_the_next_is_served(client: httpx.Client, extra, field):
    r = client.post("/v1/score", json=body(**extra))
    assert r.status_code == 422, r.text
    assert r.json()["error"]["field"] == field
    assert client.post("/v1/score", json=body()).status_code == 200
