"""Trial documents written by the client are what the service reads, and evaluations go through it."""

import numpy as np
import pytest
from screwgrasp_client import GraspClient, GraspServiceError
from screwgrasp_client.trials import make_trial, unpack_cloud, write_trial

from screwmetric.geometry.synthetic import box_scene
from service.worker.convert import trial_to_domain
from service.worker.trial import read_trial


def _trial(**overrides):
    scene = box_scene(n=1500, seed=2)
    args = dict(
        trial_id="box-pivot-1",
        points=scene.points,
        screw_axis=scene.screw.l,
        screw_point=scene.edge_mid,
        env_contacts=[(e.point, e.normal) for e in scene.env],
        object_name="box",
        task="pivot",
        seed=4,
        meta={"success": True},
    )
    return make_trial(**{**args, **overrides}), scene


def test_the_service_reads_what_the_client_writes(tmp_path):
    doc, scene = _trial(plan_options={"grid_pitch": 0.02})
    back = read_trial(write_trial(tmp_path / "t.json", doc))
    trial = trial_to_domain(back)
    np.testing.assert_allclose(trial.points, scene.points, atol=1e-7)
    np.testing.assert_allclose(unpack_cloud(doc["cloud"]), trial.points)
    assert trial.options.grid_pitch == 0.02 and len(trial.options.env_contacts) == 2
    assert (trial.object, trial.task, trial.seed, trial.meta) == ("box", "pivot", 4, {"success": True})


def test_cloud_options_ride_along_in_the_trial(tmp_path):
    doc, scene = _trial(cloud_filter="none", segment="auto", object_hint=scene_center())
    assert doc["plan"]["object_hint"] == scene.center.tolist()
    trial = trial_to_domain(read_trial(write_trial(tmp_path / "t.json", doc)))
    assert (trial.options.cloud_filter, trial.options.segment) == ("none", "auto")
    assert trial.options.object_hint == tuple(scene.center.tolist())
    plain, _ = _trial()
    assert not {"cloud_filter", "segment", "object_hint"} & set(plain["plan"])  # only when given
    with pytest.raises(GraspServiceError) as info:
        _trial(object_hint=[0.5, float("nan"), 0.1])
    assert info.value.field == "object_hint"


def scene_center():
    return box_scene(n=1500, seed=2).center


def test_bad_documents_are_refused_before_sending():
    with pytest.raises(GraspServiceError, match="trial_id"):
        _trial(trial_id="../escape")
    with pytest.raises(GraspServiceError):
        _trial(points=np.zeros((10, 2)))
    with pytest.raises(GraspServiceError):
        _trial(screw_axis=[float("nan"), 0, 1])


def test_evaluation_round_trip(base_url):
    doc, _ = _trial()
    with GraspClient(base_url) as client:
        queued = client.submit_evaluation(doc, k=5, m=50)
        assert (queued.k, queued.m, queued.trial_id) == (5, 50, "box-pivot-1")
        done = client.wait_evaluation(queued.id, timeout=60)
    assert done.status == "done" and done.fge is not None and done.fge >= 0.95
    assert set(done.result["baselines"]) == {"random", "centre"}
