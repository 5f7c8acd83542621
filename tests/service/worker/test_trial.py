"""Trial files: the documented format, its round trip and its errors."""

import json

import numpy as np
import pytest
from screwgrasp_client.trials import write_trial

from screwgrasp.benchmarks.trials import synthetic_trial
from screwmetric.errors import InvalidInputError, InvalidPointsError
from service.cloud_convert import cloud_to_domain, cloud_to_wire
from service.worker.convert import trial_to_domain
from service.worker.trial import list_trials, read_trial


def test_round_trip_keeps_the_cloud_screw_and_names(tmp_path):
    trial = synthetic_trial(1, seed=5, points=800, task="pivot")
    path = write_trial(tmp_path / "a.json", trial.model_dump(mode="json", exclude_none=True))  # as a robot writes it
    back = read_trial(path)
    assert back == trial
    domain = trial_to_domain(back)
    assert domain.points.shape == (800, 3) and domain.source == "simulated"
    assert domain.k_m() == (10, 100) and domain.k_m(3, 7) == (3, 7)
    assert len(domain.options.env_contacts) == 2
    doc = json.loads(path.read_text())
    assert doc["format"] == "screwgrasp.trial" and doc["version"] == 1


def test_cloud_packing_is_exact_float32():
    pts = np.random.default_rng(0).normal(size=(100, 3))
    back = cloud_to_domain(cloud_to_wire(pts))
    np.testing.assert_array_equal(back, pts.astype(np.float32).astype(np.float64))


def test_count_must_match_the_data():
    cloud = cloud_to_wire(np.zeros((10, 3))).model_copy(update={"count": 11})
    with pytest.raises(InvalidPointsError):
        cloud_to_domain(cloud)


def test_unknown_version_or_field_is_refused(tmp_path):
    doc = json.loads(synthetic_trial(0, points=100).model_dump_json())
    doc["version"] = 2
    (tmp_path / "v2.json").write_text(json.dumps(doc))
    with pytest.raises(InvalidInputError, match="version"):
        read_trial(tmp_path / "v2.json")
    doc["version"], doc["colour"] = 1, "red"
    (tmp_path / "extra.json").write_text(json.dumps(doc))
    with pytest.raises(InvalidInputError, match="colour"):
        read_trial(tmp_path / "extra.json")


def test_listing_needs_trials(tmp_path):
    with pytest.raises(InvalidInputError):
        list_trials(tmp_path)
    with pytest.raises(InvalidInputError):
        list_trials(tmp_path / "missing")
