"""The shipped weights: cards, checksums, golden outputs, refusal of tampered files."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from models.registry import (
    DEFAULT_MODEL,
    WEIGHTS_DIR,
    ModelChecksumError,
    ModelError,
    available_models,
    load_card,
    load_model,
)
from models.train import file_sha256

GOLDEN = Path(__file__).resolve().parents[1] / "data" / "golden_network.json"


def test_both_families_are_shipped_with_cards():
    assert {"v1", "v2"} <= set(available_models())
    assert DEFAULT_MODEL in available_models()
    for name in ("v1", "v2"):
        card = load_card(name)
        for key in ("families", "points", "seed", "epochs", "train_loss", "held_out_loss", "sha256"):
            assert key in card
        assert card["sha256"] == file_sha256(WEIGHTS_DIR / name / "model.safetensors")
    assert load_card("v1")["families"] == ["v1"]
    assert load_card("v2")["families"] == ["v1", "v2"]


def test_shipped_weights_reproduce_the_golden_outputs():
    golden = json.loads(GOLDEN.read_text())
    features = np.asarray(golden["features"], dtype=np.float32)
    for name, expected in golden["outputs"].items():
        model = load_model(name)
        assert model.card["sha256"] == golden["sha256"][name]
        np.testing.assert_allclose(model.score(features), expected, atol=1e-5)


def test_scores_are_deterministic_and_in_range():
    model = load_model(DEFAULT_MODEL)
    x = np.random.default_rng(0).uniform(-0.1, 0.1, (500, 12)).astype(np.float32)
    a, b = model.score(x), model.score(x)
    np.testing.assert_array_equal(a, b)
    # A row's score does not depend on its batch (up to float32 rounding of the BLAS blocking).
    np.testing.assert_allclose(model.score(x[:10]), a[:10], atol=1e-6)
    assert np.all((a >= 0) & (a <= 1))


def test_tampered_weights_are_refused(tmp_path):
    shutil.copytree(WEIGHTS_DIR / "v1", tmp_path / "v1")
    weights = tmp_path / "v1" / "model.safetensors"
    data = bytearray(weights.read_bytes())
    data[-5] ^= 0x01
    weights.write_bytes(bytes(data))
    with pytest.raises(ModelChecksumError) as info:
        load_model("v1", weights_dir=tmp_path)
    assert info.value.code == "model_checksum_mismatch"
    weights.unlink()
    with pytest.raises(ModelError, match="missing"):
        load_model("v1", weights_dir=tmp_path)


def test_unknown_model():
    with pytest.raises(ModelError, match="unknown model"):
        load_model("v9")
