import json
from pathlib import Path

import numpy as np
import torch

from models.data.generate import load_dataset
from models.network import NetworkConfig
from models.train import TrainConfig, file_sha256, predict, split_by_cuboid, train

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
