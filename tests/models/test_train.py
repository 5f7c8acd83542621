import json
from pathlib import Path

import numpy as np
import torch

from models.data.chunks import FAMILY_SPECS
from models.data.generate import load_dataset
from models.data.screws import V2_SCREW_FAMILIES
from models.envelope import TrainingEnvelope
from models.network import NetworkConfig
from models.train import TrainConfig, file_sha256, predict, split_by_cuboid, train, training_envelope

SAMPLE = Path(__file__).resolve().parents[1] / "data" / "datagen"


def test_split_is_by_cuboid_never_by_point():
    keys = np.array(["v1:0"] * 5 + ["v1:1"] * 5 + ["v2:0"] * 5 + ["v2:1"] * 5 + ["v2:2"] * 5)
    held = split_by_cuboid(keys, 0.4, seed=0)
    assert set(keys[held]).isdisjoint(set(keys[~held]))
    assert len(set(keys[held])) == 2
    np.testing.assert_array_equal(held, split_by_cuboid(keys, 0.4, seed=0))


def test_training_a_tiny_net_on_the_sample_lowers_the_loss(tmp_path):
    config = TrainConfig(optimizer="adam", lr=1e-2, epochs=12, batch_size=150, network=NetworkConfig(width=16))
    result = train([SAMPLE / "v1", SAMPLE / "v2"], tmp_path / "tiny", config, progress=False)
    curve = result.card["curve"]
    assert len(curve) == 12
    assert curve[-1]["train_loss"] < 0.7 * curve[0]["train_loss"]
    # Against an untrained network of the same shape on the same rows.
    data = load_dataset([SAMPLE / "v1", SAMPLE / "v2"])
    from models.features import FEATURE_NAMES
    from models.network import MetricNet

    x = np.stack([data[n] for n in FEATURE_NAMES], axis=1).astype(np.float32)
    y = data["label"]
    torch.manual_seed(0)
    untrained = MetricNet(NetworkConfig(width=16))
    untrained.set_standardisation(x.mean(0), x.std(0))
    assert np.mean((predict(result.model, x) - y) ** 2) < 0.7 * np.mean((predict(untrained, x) - y) ** 2)


def test_outputs_card_weights_and_curve(tmp_path):
    out = tmp_path / "m"
    config = TrainConfig(epochs=2, network=NetworkConfig(width=8))
    result = train([SAMPLE / "v1"], out, config, progress=False)
    card = json.loads((out / "card.json").read_text())
    assert card == json.loads(json.dumps(result.card))
    assert card["sha256"] == file_sha256(out / "model.safetensors")
    assert card["families"] == ["v1"] and card["epochs"] == 2 and card["seed"] == 0
    assert card["training"]["optimizer"] == "sgd" and card["training"]["lr"] == 1e-3
    assert card["training"]["batch_size"] == 150
    for key in ("train_loss", "held_out_loss", "held_out_spearman_median", "held_out_top10_fraction_median"):
        assert np.isfinite(card[key])
    assert card["cuboids"]["held_out"] >= 1 and card["points"]["held_out"] > 0
    assert (out / "loss_curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_card_states_the_training_envelope(tmp_path):
    config = TrainConfig(epochs=1, network=NetworkConfig(width=8))
    card = train([SAMPLE / "v1", SAMPLE / "v2"], tmp_path / "m", config, progress=False).card
    written = json.loads((tmp_path / "m" / "card.json").read_text())["envelope"]
    assert written == card["envelope"]
    # The union of the two families' box ranges, by hand from docs/data.md's table.
    env = TrainingEnvelope.from_dict(written)
    assert env.extents_low == (0.04, 0.02, 0.04) and env.extents_high == (0.30, 0.078, 0.32)
    assert env.screw_families == ("pivot", "horizontal", "pour", "vertical", "long_axis", "random")
    assert env.env_contacts == "pivot_edge_ends"
    # The farthest axis is a pour axis up to 5 cm above the top of the tallest, widest box: through
    # (0.15, 0.039, 0.16 + 0.05), beyond a random axis (0.1 sqrt 3 = 0.173) and the box (0.223).
    assert abs(env.axis_distance_max - np.linalg.norm([0.15, 0.039, 0.21])) < 1e-12


def test_training_envelope_of_each_family():
    v1 = training_envelope(["v1"])
    assert v1.screw_families == ("pivot",)
    assert v1.extents_low == FAMILY_SPECS["v1"].extents_low and v1.extents_high == FAMILY_SPECS["v1"].extents_high
    # Pivots alone: the axis is a bottom edge, at most half the largest box's diagonal away.
    assert abs(v1.axis_distance_max - 0.5 * np.linalg.norm([0.25, 0.075, 0.30])) < 1e-12
    v3 = training_envelope(["v1", "v2", "v3"])
    assert v3.extents_low == (0.01, 0.005, 0.01) and v3.extents_high == (0.35, 0.078, 0.35)
    assert set(v3.screw_families) == set(V2_SCREW_FAMILIES)
    assert v3.box_violations([0.07, 0.0127, 0.045]) == []  # the domino box of issue #12
    assert training_envelope(["v1", "v2"]).box_violations([0.07, 0.0127, 0.045])
