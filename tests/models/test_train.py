import json
from pathlib import Path

import numpy as np
import pytest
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


# --- issue #12: --init, --weight-decay, --keep -------------------------------------------------


def _held_out_rows(dirs, fraction=0.2, seed=0):
    """Features, labels and group keys of the held-out cuboids (the split is tested above)."""
    from models.features import FEATURE_NAMES

    data = load_dataset(dirs)
    x = np.stack([data[n] for n in FEATURE_NAMES], axis=1).astype(np.float32)
    held = split_by_cuboid(data["cuboid_key"], fraction, seed)
    return x[held], data["label"][held].astype(np.float32), data["group_key"][held]


def _net_from_file(path, width):
    from safetensors.torch import load_file

    from models.network import MetricNet

    net = MetricNet(NetworkConfig(width=width))
    net.load_state_dict(load_file(str(path)))
    return net.eval()


def _held_out_mse(net, x, y):
    with torch.no_grad():
        pred = net(torch.from_numpy(x)).numpy().astype(np.float64)
    return float(np.mean((pred - y.astype(np.float64)) ** 2))


def _steps_per_epoch(n_train, batch):
    """Optimiser steps in one epoch: every batch of at least two rows (BatchNorm needs two)."""
    return sum(1 for begin in range(0, n_train, batch) if min(batch, n_train - begin) >= 2)


def _write_model_dir(weights_dir, name, net):
    """A registry model directory by hand: safetensors with the network metadata, card with sha256."""
    from safetensors.torch import save_file

    d = weights_dir / name
    d.mkdir(parents=True)
    state = {k: v.detach().contiguous() for k, v in net.state_dict().items()}
    save_file(state, str(d / "model.safetensors"), metadata={"network": json.dumps(net.config.to_dict())})
    (d / "card.json").write_text(json.dumps({"name": name, "sha256": file_sha256(d / "model.safetensors")}))
    return d / "model.safetensors"


def _saturated_init(tmp_path, seed, standardisation=None):
    """A width-8 network whose output is saturated (zero head weights, bias 100: zero gradient),
    written as the model ``saturated`` under ``tmp_path / "weights"``; returns that directory and
    its parameters as saved."""
    from safetensors.torch import load_file

    from models.network import MetricNet

    torch.manual_seed(seed)
    net = MetricNet(NetworkConfig(width=8))
    if standardisation is not None:
        net.set_standardisation(*standardisation)
    with torch.no_grad():
        net.head.weight.zero_()
        net.head.bias.fill_(100.0)
    weights = tmp_path / "weights"
    return weights, load_file(str(_write_model_dir(weights, "saturated", net)))


def test_keep_best_writes_the_weights_of_the_lowest_held_out_loss(tmp_path):
    dirs = [SAMPLE / "v1", SAMPLE / "v2"]
    # A large lr so the held-out curve is not monotone: the best epoch is not the last.
    kw = {"optimizer": "adam", "lr": 0.05, "epochs": 8, "network": NetworkConfig(width=8)}
    best = train(dirs, tmp_path / "best", TrainConfig(keep="best", **kw), progress=False)
    last = train(dirs, tmp_path / "last", TrainConfig(**kw), progress=False)
    losses = [c["held_out_loss"] for c in best.card["curve"]]
    assert [c["held_out_loss"] for c in last.card["curve"]] == losses  # keep does not change the run
    k = int(np.argmin(losses))
    assert k + 1 < len(losses) and losses[-1] > 1.05 * losses[k], "the test needs a best epoch before the last"

    x, y, groups = _held_out_rows(dirs)
    saved = _net_from_file(tmp_path / "best" / "model.safetensors", 8)
    assert abs(_held_out_mse(saved, x, y) - losses[k]) <= 1e-6 * losses[k]
    saved_last = _net_from_file(tmp_path / "last" / "model.safetensors", 8)
    assert abs(_held_out_mse(saved_last, x, y) - losses[-1]) <= 1e-6 * losses[-1]

    card = json.loads((tmp_path / "best" / "card.json").read_text())
    assert card["kept"] == {"rule": "best", "epoch": k + 1, "held_out_loss": losses[k]}
    assert card["held_out_loss"] == losses[k] and card["train_loss"] == best.card["curve"][k]["train_loss"]
    assert card["sha256"] == file_sha256(tmp_path / "best" / "model.safetensors") != last.card["sha256"]
    assert card["training"]["keep"] == "best" and last.card["kept"]["epoch"] == 8
    # The card's held-out ranking metrics are the kept weights', as is the returned model.
    from models.metrics import group_metrics

    with torch.no_grad():
        scores = saved(torch.from_numpy(x)).numpy().astype(np.float64)
    assert card["held_out_spearman_median"] == pytest.approx(group_metrics(groups, y, scores).spearman_median)
    np.testing.assert_allclose(predict(best.model, x), scores, rtol=0, atol=1e-6)


def test_init_with_lr_zero_keeps_the_init_parameters_and_standardisation(tmp_path):
    weights = tmp_path / "weights"
    init_cfg = TrainConfig(optimizer="adam", lr=1e-2, epochs=1, seed=7, network=NetworkConfig(width=8))
    train([SAMPLE / "v1"], weights / "tiny", init_cfg, progress=False)
    init_file = weights / "tiny" / "model.safetensors"
    from safetensors.torch import load_file

    init_state = load_file(str(init_file))
    for optimizer in ("adam", "sgd"):
        cfg = TrainConfig(optimizer=optimizer, lr=0.0, epochs=2, network=NetworkConfig(width=8))
        result = train(
            [SAMPLE / "v1", SAMPLE / "v2"],
            tmp_path / optimizer,
            cfg,
            progress=False,
            init="tiny",
            init_weights_dir=weights,
        )
        saved = load_file(str(tmp_path / optimizer / "model.safetensors"))
        for name, _ in result.model.named_parameters():
            assert torch.equal(saved[name], init_state[name]), name
        # The init's input standardisation (v1 only), not one of the new data (v1 + v2).
        assert torch.equal(saved["feature_std"], init_state["feature_std"])
        assert torch.equal(saved["feature_mean"], init_state["feature_mean"])
        assert result.card["init"] == {"name": "tiny", "sha256": file_sha256(init_file)}
    fresh = train([SAMPLE / "v1", SAMPLE / "v2"], tmp_path / "fresh", cfg, progress=False)
    assert fresh.card["init"] is None
    assert not torch.equal(
        load_file(str(tmp_path / "fresh" / "model.safetensors"))["feature_std"], init_state["feature_std"]
    )


def test_init_refuses_another_width_a_tampered_file_and_an_unknown_name(tmp_path):
    from models.network import MetricNet
    from models.registry import ModelChecksumError, ModelError
    from screwmetric.errors import InvalidInputError

    weights = tmp_path / "weights"
    torch.manual_seed(3)
    path = _write_model_dir(weights, "w8", MetricNet(NetworkConfig(width=8)))
    cfg16 = TrainConfig(epochs=1, network=NetworkConfig(width=16))
    with pytest.raises(InvalidInputError, match="width 8") as err:
        train([SAMPLE / "v1"], tmp_path / "a", cfg16, progress=False, init="w8", init_weights_dir=weights)
    assert err.value.field == "init"
    raw = bytearray(path.read_bytes())
    raw[-1] ^= 0x01  # one bit of the last tensor's data
    path.write_bytes(bytes(raw))
    cfg8 = TrainConfig(epochs=1, network=NetworkConfig(width=8))
    with pytest.raises(ModelChecksumError):
        train([SAMPLE / "v1"], tmp_path / "b", cfg8, progress=False, init="w8", init_weights_dir=weights)
    with pytest.raises(ModelError, match="unknown model"):
        train([SAMPLE / "v1"], tmp_path / "c", cfg8, progress=False, init="nope", init_weights_dir=weights)
    assert not (tmp_path / "b" / "model.safetensors").exists()


@pytest.mark.filterwarnings("ignore:All-NaN slice")  # constant scores: no Spearman
def test_adam_weight_decay_is_decoupled_shrinking_parameters_of_zero_gradient_geometrically(tmp_path):
    """A saturated output (head bias 100, sigmoid exactly 1.0 in float32) has a zero gradient
    everywhere, so Adam moves nothing and AdamW's decoupled decay alone scales every parameter by
    ``1 - lr * wd`` per step; an L2 term in the gradient would instead meet Adam's normalisation
    and move each parameter by about ``lr`` per step whatever its size."""
    from safetensors.torch import load_file

    x, _, _ = _held_out_rows([SAMPLE / "v1"])
    weights, p0 = _saturated_init(tmp_path, 5, (x.mean(0), x.std(0)))
    lr, wd, epochs, batch = 0.01, 2.0, 2, 150
    for decay in (0.0, wd):
        cfg = TrainConfig(
            optimizer="adam", lr=lr, weight_decay=decay, epochs=epochs, batch_size=batch, network=NetworkConfig(width=8)
        )
        result = train(
            [SAMPLE / "v1"], tmp_path / f"wd{decay}", cfg, progress=False, init="saturated", init_weights_dir=weights
        )
        steps = epochs * _steps_per_epoch(result.card["points"]["train"], batch)
        assert steps >= 20
        saved = load_file(str(tmp_path / f"wd{decay}" / "model.safetensors"))
        factor = (1.0 - lr * decay) ** steps
        for name, _ in result.model.named_parameters():
            expected = p0[name].double() * factor
            np.testing.assert_allclose(
                saved[name].double().numpy(), expected.numpy(), rtol=1e-4, atol=1e-30, err_msg=name
            )
        assert result.card["training"]["weight_decay"] == decay
        assert result.card["weight_decay_form"] == ("none" if decay == 0 else "decoupled (torch.optim.AdamW)")


@pytest.mark.filterwarnings("ignore:All-NaN slice")  # constant scores: no Spearman
def test_sgd_weight_decay_is_an_l2_term_in_the_gradient(tmp_path):
    """The same zero-gradient network under SGD with momentum: the gradient is ``wd * p`` alone,
    so each parameter follows ``b <- mu b + wd p; p <- p - lr b`` (a linear recurrence per
    parameter, solved here by iterating the 2 x 2 matrix in float64)."""
    from safetensors.torch import load_file

    weights, p0 = _saturated_init(tmp_path, 6)
    lr, wd, mu, batch = 0.01, 1.0, 0.9, 150
    cfg = TrainConfig(
        optimizer="sgd", lr=lr, momentum=mu, weight_decay=wd, epochs=1, batch_size=batch, network=NetworkConfig(width=8)
    )
    result = train([SAMPLE / "v1"], tmp_path / "sgd", cfg, progress=False, init="saturated", init_weights_dir=weights)
    steps = _steps_per_epoch(result.card["points"]["train"], batch)
    state = np.array([1.0, 0.0])  # (p, b) for p0 = 1; torch's first step sets b = g
    for step in range(steps):
        g = wd * state[0]
        b = g if step == 0 else mu * state[1] + g
        state = np.array([state[0] - lr * b, b])
    saved = load_file(str(tmp_path / "sgd" / "model.safetensors"))
    assert state[0] < 0.9  # the decay bites
    for name, _ in result.model.named_parameters():
        np.testing.assert_allclose(
            saved[name].double().numpy(), p0[name].double().numpy() * state[0], rtol=1e-4, atol=1e-30
        )
    assert result.card["weight_decay_form"].startswith("L2")


def test_defaults_are_the_plain_optimisers_and_the_last_epoch():
    from models.network import MetricNet
    from models.train import make_optimiser

    cfg = TrainConfig()
    assert cfg.weight_decay == 0.0 and cfg.keep == "last"
    net = MetricNet(NetworkConfig(width=4))
    assert type(make_optimiser(net, TrainConfig(optimizer="adam"))) is torch.optim.Adam
    assert type(make_optimiser(net, TrainConfig(optimizer="adam", weight_decay=0.1))) is torch.optim.AdamW
    sgd = make_optimiser(net, cfg)
    assert type(sgd) is torch.optim.SGD and sgd.param_groups[0]["weight_decay"] == 0.0


def test_bad_weight_decay_and_keep_are_refused(tmp_path):
    from screwmetric.errors import InvalidInputError

    with pytest.raises(InvalidInputError) as err:
        train([SAMPLE / "v1"], tmp_path / "a", TrainConfig(epochs=1, weight_decay=-1.0), progress=False)
    assert err.value.field == "weight_decay"
    with pytest.raises(InvalidInputError) as err:
        train([SAMPLE / "v1"], tmp_path / "b", TrainConfig(epochs=1, keep="first"), progress=False)  # type: ignore[arg-type]
    assert err.value.field == "keep"


def test_cli_train_init_from_the_shipped_v2(tmp_path):
    from typer.testing import CliRunner

    from models.registry import load_card
    from screwgrasp.cli import app

    runner = CliRunner()
    base = ["train", "--data", str(SAMPLE / "v1"), "--out", str(tmp_path / "m"), "--epochs", "2", "--json"]
    args = [*base, "--init", "v2", "--optimizer", "adam", "--lr", "0", "--weight-decay", "0.5", "--keep", "best"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    card = json.loads(result.stdout)
    assert card["init"] == {"name": "v2", "sha256": load_card("v2")["sha256"]}
    assert card["training"]["weight_decay"] == 0.5 and card["training"]["keep"] == "best"
    assert card["kept"]["rule"] == "best" and card["kept"]["epoch"] in (1, 2)
    assert card["weight_decay_form"] == "decoupled (torch.optim.AdamW)"
    bad = runner.invoke(app, [*base, "--keep", "first"])
    assert bad.exit_code == 2
    narrow = runner.invoke(app, [*base, "--init", "v2", "--width", "8"])
    assert narrow.exit_code == 2 and json.loads(narrow.stdout)["error"]["field"] == "init"
