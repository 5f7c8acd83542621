"""The shipped weights: cards, checksums, scores against independent oracles, refusal of tampered files."""

import shutil

import numpy as np
import pytest
from safetensors.numpy import load_file

from models.features import pair_features
from models.metrics import spearman
from models.registry import (
    DEFAULT_MODEL,
    WEIGHTS_DIR,
    ModelChecksumError,
    ModelError,
    available_models,
    load_card,
    load_model,
    model_envelope,
)
from models.train import file_sha256, training_envelope
from screwmetric.geometry.screw import screw_from_axis_point
from screwmetric.socp import MetricParams
from screwmetric.socp.fast import solve_batch
from tests.models.numpy_net import numpy_scores


def test_every_family_is_shipped_with_a_card():
    assert {"v1", "v2", "v3"} <= set(available_models())
    assert DEFAULT_MODEL in available_models()
    for name in ("v1", "v2", "v3"):
        card = load_card(name)
        for key in ("families", "points", "seed", "epochs", "train_loss", "held_out_loss", "sha256"):
            assert key in card
        assert card["sha256"] == file_sha256(WEIGHTS_DIR / name / "model.safetensors")
    assert load_card("v1")["families"] == ["v1"]
    assert load_card("v2")["families"] == ["v1", "v2"]
    assert load_card("v3")["families"] == ["v1", "v2", "v3"]
    # v3 is v2 fine-tuned: its card names the weights it started from, by checksum.
    assert load_card("v3")["init"] == {"name": "v2", "sha256": load_card("v2")["sha256"]}


@pytest.mark.parametrize("name", ["v1", "v2", "v3"])
def test_cards_state_the_envelope_of_their_families(name):
    card = load_card(name)
    assert card["envelope"] == training_envelope(card["families"]).to_dict()
    env = model_envelope(card)
    assert env == training_envelope(card["families"])
    assert env.box_violations([0.1, 0.06, 0.2]) == []  # the pivot test's box is inside all three
    # The domino box of issue #12 (12.7 mm jaw side) is outside v1 and v2; v3 was trained on such boxes.
    assert bool(env.box_violations([0.07, 0.0127, 0.045])) == (name != "v3")
    # A glue stick lying down (28 mm across, 110 mm long): inside v3's envelope, under v2's 40 mm.
    assert bool(env.box_violations([0.11, 0.028, 0.028])) == (name != "v3")


def test_a_card_without_an_envelope_is_refused():
    with pytest.raises(ModelError, match="envelope"):
        model_envelope({"name": "old"})


@pytest.mark.parametrize("name", ["v1", "v2", "v3"])
def test_shipped_scores_are_the_weights_through_the_documented_equations(name):
    # The served module folds BatchNorm into the linear layers; the numpy reading of the equations
    # takes the safetensors file as it is on disk.
    model = load_model(name)
    x = np.random.default_rng(0).uniform(-0.1, 0.1, (500, 12)).astype(np.float32)
    x[:, 6:9] /= np.linalg.norm(x[:, 6:9], axis=1, keepdims=True)  # a unit direction l, like a screw
    state = load_file(WEIGHTS_DIR / name / "model.safetensors")
    config = model.card["network"]
    expected = numpy_scores(state, x, config["depth"], config["skip_every"])
    np.testing.assert_allclose(model.score(x), expected, atol=1e-5)


@pytest.mark.parametrize("name", ["v1", "v2", "v3"])
def test_shipped_weights_rank_a_pivot_grid_like_the_socp(name):
    # The paper's family: a 10 x 6 x 20 cm box pivoting about its bottom edge at x = +5 cm (table
    # contacts at the edge's ends), the screw along the edge in the direction that lifts the centre
    # of mass, contacts on the +/-y faces. The SOCP is the oracle: eta grows away from the edge.
    dx, dy, dz = 0.1, 0.06, 0.2
    x, z = np.meshgrid(np.linspace(-0.045, 0.045, 7), np.linspace(-0.09, 0.09, 9), indexing="ij")
    c1 = np.stack([x.ravel(), np.full(x.size, -dy / 2), z.ravel()], axis=1)
    contacts = np.stack([c1, c1 * [1, -1, 1]], axis=1)
    normals = np.broadcast_to(np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]]), contacts.shape)
    env = np.array([[dx / 2, -dy / 2, -dz / 2], [dx / 2, dy / 2, -dz / 2]])
    screw = screw_from_axis_point([0.0, 1.0, 0.0], [dx / 2, 0.0, -dz / 2])
    socp = solve_batch(contacts, normals, screw.l, env, np.tile([0.0, 0.0, 1.0], (2, 1)), MetricParams())
    assert socp.feasible.all()
    scores = load_model(name).score(pair_features(contacts, screw))
    assert spearman(socp.eta, scores) >= 0.95  # 0.98 (v1 and v2) when written
    assert np.argmax(scores) == np.argmax(socp.eta)


def test_scores_are_deterministic_and_batch_independent():
    model = load_model(DEFAULT_MODEL)
    x = np.random.default_rng(0).uniform(-0.1, 0.1, (500, 12)).astype(np.float32)
    a, b = model.score(x), model.score(x)
    np.testing.assert_array_equal(a, b)
    # A row's score does not depend on its batch (up to float32 rounding of the BLAS blocking).
    np.testing.assert_allclose(model.score(x[:10]), a[:10], atol=1e-6)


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


def _pivot_grid(dx: float, dy: float, dz: float, n: int = 7):
    """Contact pairs on the +/-y faces of a (dx, dy, dz) box, pivoting about its bottom edge at +x.

    Table contacts at the edge's ends; the screw along +y through the edge, which lifts the centre
    of mass. Returns (contacts (N, 2, 3), normals (N, 2, 3), screw, env (2, 3)).
    """
    x, z = np.meshgrid(np.linspace(-0.45 * dx, 0.45 * dx, n), np.linspace(-0.45 * dz, 0.45 * dz, n), indexing="ij")
    c1 = np.stack([x.ravel(), np.full(x.size, -dy / 2), z.ravel()], axis=1)
    contacts = np.stack([c1, c1 * [1, -1, 1]], axis=1)
    normals = np.broadcast_to(np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]]), contacts.shape)
    env = np.array([[dx / 2, -dy / 2, -dz / 2], [dx / 2, dy / 2, -dz / 2]])
    return contacts, normals, screw_from_axis_point([0.0, 1.0, 0.0], [dx / 2, 0.0, -dz / 2]), env


def test_v3_ranks_the_domino_box_of_issue_12_like_the_socp():
    # Issue #12's worst blind spot: the domino (70 x 12.7 x 45 mm), 10 of 10 trials below FGE 0.9
    # with v2. The SOCP on the same grid is the oracle; v2 is shown beside it, outside its envelope.
    contacts, normals, screw, env = _pivot_grid(0.07, 0.0127, 0.045)
    socp = solve_batch(contacts, normals, screw.l, env, np.tile([0.0, 0.0, 1.0], (2, 1)), MetricParams())
    assert socp.feasible.all()
    features = pair_features(contacts, screw)
    v3 = spearman(socp.eta, load_model("v3").score(features))
    v2 = spearman(socp.eta, load_model("v2").score(features))
    assert v3 >= 0.95
    assert v3 > v2
