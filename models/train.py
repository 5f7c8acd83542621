"""``screwgrasp train``: fit the metric network to SOCP labels, held out by cuboid.

The held-out split is by cuboid, never by point: pairs of one cuboid are strongly correlated, so a
point split would measure memorisation. Every epoch reports the training loss (mean over batches)
and the held-out loss (eval mode); the run ends with held-out ranking metrics per group
(:mod:`models.metrics`), overall and per data family, and writes the weights (safetensors), the
model card (JSON) and the loss curve (PNG).

Three options, all off by default (a run without them is the same, bit for bit, as before they
existed): ``init`` starts from a shipped model's weights instead of a fresh initialisation (a
fine-tune), :attr:`TrainConfig.weight_decay` regularises, and :attr:`TrainConfig.keep` ``"best"``
keeps the weights of the epoch with the lowest held-out loss instead of the last epoch's.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
from numpy.typing import NDArray
from safetensors.torch import save_file

from models.data.chunks import family_screw_families, family_spec
from models.data.generate import load_dataset
from models.envelope import MU_SIGMAS, TrainingEnvelope
from models.features import FEATURE_NAMES
from models.metrics import group_metrics
from models.network import MetricNet, NetworkConfig
from screwmetric.errors import InvalidInputError
from screwmetric.socp.problem import MetricParams

WEIGHTS_FILE = "model.safetensors"
CARD_FILE = "card.json"
CURVE_FILE = "loss_curve.png"


@dataclass(frozen=True)
class TrainConfig:
    """Training hyper-parameters (the paper's defaults unless docs/network.md says otherwise).

    Attributes:
        optimizer: ``sgd`` (the paper's) or ``adam``.
        lr: Learning rate.
        momentum: SGD momentum.
        epochs: Passes over the training set.
        batch_size: Pairs per step.
        held_out_fraction: Fraction of cuboids held out.
        seed: Seed of the split, the initialisation and the shuffling.
        network: Architecture.
        weight_decay: Weight decay on every parameter (weights, biases and BatchNorm scales), 0 for
            none. With ``adam`` it is decoupled (``torch.optim.AdamW``: each step multiplies the
            parameters by ``1 - lr * weight_decay`` besides the Adam step); with ``sgd`` it is
            SGD's own, an L2 term ``weight_decay * p`` added to the gradient before the momentum.
            At 0 the optimiser is the plain ``Adam`` / ``SGD`` of before.
        keep: Which weights the run writes and returns: ``last`` (the last epoch's) or ``best``
            (those of the epoch with the lowest held-out loss, the first such epoch on a tie).
            ``best`` selects on the held-out cuboids, so the card's held-out metrics then flatter
            the network a little; fresh cuboids (``screwgrasp model eval``) do not.
    """

    optimizer: Literal["sgd", "adam"] = "sgd"
    lr: float = 1e-3
    momentum: float = 0.9
    epochs: int = 150
    batch_size: int = 150
    held_out_fraction: float = 0.2
    seed: int = 0
    network: NetworkConfig = field(default_factory=NetworkConfig)
    weight_decay: float = 0.0
    keep: Literal["best", "last"] = "last"

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form."""
        return asdict(self)


@dataclass(frozen=True)
class TrainResult:
    """What a training run produced.

    Attributes:
        out: Directory with the weights, card and curve.
        card: The model card (also written as ``card.json``).
        model: The trained network (eval mode).
    """

    out: Path
    card: dict[str, Any]
    model: MetricNet


def split_by_cuboid(cuboid_keys: NDArray[Any], fraction: float, seed: int) -> NDArray[np.bool_]:
    """Boolean mask of held-out rows: a seeded ``fraction`` of the distinct cuboids (at least one)."""
    unique = np.unique(cuboid_keys)
    rng = np.random.default_rng(seed)
    n_held = max(1, round(fraction * unique.shape[0])) if unique.shape[0] > 1 else 0
    held = set(rng.permutation(unique)[:n_held].tolist())
    return np.array([k in held for k in cuboid_keys.tolist()], dtype=bool)


def predict(model: torch.nn.Module, features: NDArray[np.float32], batch: int = 65536) -> NDArray[np.float64]:
    """Model outputs for (N, 12) features, in eval mode without gradients, shape (N,)."""
    model.eval()
    out = []
    with torch.inference_mode():
        for start in range(0, features.shape[0], batch):
            out.append(model(torch.from_numpy(np.ascontiguousarray(features[start : start + batch]))).numpy())
    return np.concatenate(out).astype(np.float64) if out else np.zeros(0)


def file_sha256(path: Path) -> str:
    """Hex sha256 of a file."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def weight_decay_form(config: TrainConfig) -> str:
    """How ``config`` applies its weight decay, in words (the card's ``weight_decay_form``)."""
    if config.weight_decay == 0:
        return "none"
    if config.optimizer == "adam":
        return "decoupled (torch.optim.AdamW)"
    return "L2 term in the gradient (torch.optim.SGD weight_decay)"


def make_optimiser(model: torch.nn.Module, config: TrainConfig) -> torch.optim.Optimizer:
    """The optimiser of ``config`` over every parameter of ``model``.

    ``adam``: ``torch.optim.Adam``, or ``torch.optim.AdamW`` (decoupled decay) when
    ``weight_decay > 0``; ``sgd``: ``torch.optim.SGD`` with ``momentum`` and ``weight_decay``
    (coupled, 0 by default, which is SGD's own default).
    """
    if config.optimizer == "adam":
        if config.weight_decay > 0:
            return torch.optim.AdamW(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)
        return torch.optim.Adam(model.parameters(), lr=config.lr)
    return torch.optim.SGD(model.parameters(), lr=config.lr, momentum=config.momentum, weight_decay=config.weight_decay)


def _safetensors_metadata(raw: bytes) -> dict[str, str]:
    """The ``__metadata__`` of a safetensors file's bytes (8-byte little-endian header length, JSON)."""
    n = int.from_bytes(raw[:8], "little")
    header = json.loads(raw[8 : 8 + n])
    meta: dict[str, str] = header.get("__metadata__") or {}
    return meta


def load_init_state(
    name: str, network: NetworkConfig, weights_dir: str | Path | None = None
) -> tuple[dict[str, torch.Tensor], dict[str, str]]:
    """The state dict of shipped model ``name``, to start a run from (``train(init=...)``).

    The model is loaded through :func:`models.registry.load_model`, which refuses weights whose
    sha256 differs from their card's; the bytes then read are hashed again against the card.

    Args:
        name: Model name: its directory under ``weights_dir``.
        network: The run's architecture; the model's must be the same.
        weights_dir: Where the models live (:data:`models.registry.WEIGHTS_DIR` when ``None``).

    Returns:
        The state dict (parameters and buffers: input standardisation, BatchNorm statistics) and
        ``{"name", "sha256"}`` for the card.

    Raises:
        ModelError: unknown model or missing weights.
        ModelChecksumError: the weights do not match their card.
        InvalidInputError: the model's architecture (width, depth, skips) is not ``network``.
    """
    from safetensors.torch import load as load_bytes

    from models import registry  # here, not at the top: models.registry imports this module

    wdir = registry.WEIGHTS_DIR if weights_dir is None else Path(weights_dir)
    card = registry.load_model(name, wdir).card
    raw = (wdir / name / card.get("weights_file", WEIGHTS_FILE)).read_bytes()
    digest = hashlib.sha256(raw).hexdigest()
    if digest != card.get("sha256"):
        raise registry.ModelChecksumError(
            f"model {name!r}: weights sha256 {digest[:12]}... changed after they were verified", field="init"
        )
    theirs = NetworkConfig(**json.loads(_safetensors_metadata(raw).get("network", "{}")))
    if theirs != network:
        raise InvalidInputError(
            f"--init {name}: that network has width {theirs.width}, depth {theirs.depth}, skip every "
            f"{theirs.skip_every}; this run asks for width {network.width}, depth {network.depth}, skip every "
            f"{network.skip_every} (pass --width {theirs.width})",
            field="init",
        )
    return load_bytes(raw), {"name": name, "sha256": digest}


def training_envelope(families: Sequence[str]) -> TrainingEnvelope:
    """The envelope of a network trained on data ``families``: their box ranges and screw families.

    The union of each family's ``(extents_low, extents_high)`` (:data:`models.data.chunks.FAMILY_SPECS`)
    and of their screw families (``pivot`` for v1, the eight v2 screws for v2 and v3); the friction
    draws' range (:data:`~models.envelope.MU_SIGMAS` sigmas of each family's draws, clipped at their
    floor) and the SOCP parameters the labels held fixed (``MetricParams``' defaults); the card's
    ``envelope`` is its :meth:`~models.envelope.TrainingEnvelope.to_dict`.

    Raises:
        InvalidInputError: no family, or an unknown one.
    """
    if not families:
        raise InvalidInputError("a training envelope needs at least one data family", field="families")
    specs = [family_spec(f) for f in families]
    screws = [s for f in families for s in family_screw_families(f)]
    mu_low = round(min(max(s.mu_min, s.mu_mean - MU_SIGMAS * s.mu_std) for s in specs), 9)
    mu_high = round(max(s.mu_mean + MU_SIGMAS * s.mu_std for s in specs), 9)
    defaults = asdict(MetricParams())  # the labels' other parameters (models.data.chunks)
    fixed = {
        name: tuple(v) if isinstance(v, (list, tuple)) else float(v) for name, v in defaults.items() if name != "mu"
    }
    return TrainingEnvelope.from_box_ranges(
        [(spec.extents_low, spec.extents_high) for spec in specs], screws, (mu_low, mu_high), fixed
    )


def _plot_curve(path: Path, curve: list[dict[str, float]], title: str, kept: int | None = None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    epochs = [c["epoch"] for c in curve]
    fig, ax = plt.subplots(figsize=(6, 4), dpi=110)
    ax.plot(epochs, [c["train_loss"] for c in curve], label="train")
    ax.plot(epochs, [c["held_out_loss"] for c in curve], label="held-out cuboids")
    if kept is not None:
        ax.plot([kept], [curve[kept - 1]["held_out_loss"]], "o", color="black", label=f"kept (epoch {kept})")
    ax.set_yscale("log")
    ax.set_xlabel("epoch")
    ax.set_ylabel("MSE")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def train(
    data_dirs: Sequence[str | Path],
    out: str | Path,
    config: TrainConfig | None = None,
    *,
    name: str | None = None,
    progress: bool = True,
    init: str | None = None,
    init_weights_dir: str | Path | None = None,
) -> TrainResult:
    """Train a metric network on one or more datasets.

    Args:
        data_dirs: Dataset directories from ``screwgrasp datagen``.
        out: Output directory (created): ``model.safetensors``, ``card.json``, ``loss_curve.png``.
        config: Hyper-parameters (the paper's defaults when ``None``).
        name: Model name for the card (default: the output directory's name).
        progress: Show a progress bar over epochs.
        init: Start from this shipped model's weights (:func:`load_init_state`: checksum verified,
            same architecture) instead of a fresh initialisation; its input standardisation and
            BatchNorm statistics come with it (the standardisation stays fixed, so the weights keep
            their meaning). The card's ``init`` records its name and sha256 (``None`` without).
        init_weights_dir: Where ``init`` lives (``models/weights`` when ``None``).

    Returns:
        The trained model and its card. With ``config.keep == "best"`` the model, the weights file,
        its sha256 and the card's losses and held-out metrics are those of the kept epoch
        (``card["kept"]``).

    Raises:
        InvalidInputError: no data, fewer than two cuboids, a negative weight decay, an unknown
            ``keep``, or an ``init`` of another architecture.
        ModelError: ``init`` is unknown or its weights do not match their card.
    """
    cfg = config or TrainConfig()
    if not cfg.weight_decay >= 0:
        raise InvalidInputError(f"weight decay must be >= 0, got {cfg.weight_decay}", field="weight_decay")
    if cfg.keep not in ("best", "last"):
        raise InvalidInputError(f"keep must be best or last, got {cfg.keep!r}", field="keep")
    init_state, init_record = (None, None) if init is None else load_init_state(init, cfg.network, init_weights_dir)
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    start_time = time.perf_counter()
    data = load_dataset(data_dirs)
    features = np.stack([data[n] for n in FEATURE_NAMES], axis=1).astype(np.float32)
    labels = data["label"].astype(np.float32)
    keys = data["cuboid_key"]
    if np.unique(keys).shape[0] < 2:
        raise InvalidInputError("training needs at least two cuboids (one is held out)", field="data")
    held = split_by_cuboid(keys, cfg.held_out_fraction, cfg.seed)
    train_x, train_y = torch.from_numpy(features[~held]), torch.from_numpy(labels[~held])
    held_x, held_y = torch.from_numpy(features[held]), torch.from_numpy(labels[held])

    torch.manual_seed(cfg.seed)
    model = MetricNet(cfg.network)
    model.set_standardisation(features[~held].mean(axis=0), features[~held].std(axis=0))
    if init_state is not None:
        model.load_state_dict(init_state)  # strict: every parameter and buffer, the standardisation too
    optimiser = make_optimiser(model, cfg)
    loss_fn = torch.nn.MSELoss()
    generator = torch.Generator().manual_seed(cfg.seed)
    curve: list[dict[str, float]] = []
    best_loss, best_epoch, best_state = math.inf, 0, None

    from tqdm import tqdm

    bar = tqdm(range(1, cfg.epochs + 1), unit="epoch", disable=not progress, desc=f"train {name or out_dir.name}")
    n_train = train_x.shape[0]
    for epoch in bar:
        model.train()
        order = torch.randperm(n_train, generator=generator)
        total, batches = 0.0, 0
        for begin in range(0, n_train, cfg.batch_size):
            idx = order[begin : begin + cfg.batch_size]
            if idx.shape[0] < 2:  # BatchNorm needs two samples
                continue
            optimiser.zero_grad(set_to_none=True)
            loss = loss_fn(model(train_x[idx]), train_y[idx])
            loss.backward()
            optimiser.step()
            total += float(loss.detach())
            batches += 1
        held_pred = predict(model, held_x.numpy())
        held_loss = float(np.mean((held_pred - held_y.numpy()) ** 2))
        curve.append({"epoch": epoch, "train_loss": total / max(batches, 1), "held_out_loss": held_loss})
        if cfg.keep == "best" and held_loss < best_loss:
            best_loss, best_epoch = held_loss, epoch
            best_state = {k: v.detach().clone() for k, v in model.state_dict().items()}
        bar.set_postfix(train=f"{curve[-1]['train_loss']:.4f}", held_out=f"{held_loss:.4f}")
    bar.close()

    kept_epoch = cfg.epochs
    if best_state is not None:  # keep == "best" (and some held-out loss was finite)
        model.load_state_dict(best_state)
        kept_epoch = best_epoch
    kept = curve[kept_epoch - 1]
    model.eval()
    held_scores = predict(model, features[held])
    overall = group_metrics(data["group_key"][held], labels[held], held_scores)
    per_family: dict[str, dict[str, float]] = {}
    for fam in np.unique(data["family"][held]).tolist():
        mask = data["family"][held] == fam
        fm = group_metrics(data["group_key"][held][mask], labels[held][mask], held_scores[mask])
        per_family[str(fam)] = {
            "spearman_median": fm.spearman_median,
            "top10_fraction_median": fm.top10_fraction_median,
            "groups": fm.groups,
        }
    per_screw: dict[str, dict[str, float]] = {}
    for sf in np.unique(data["screw_family"][held]).tolist():
        mask = data["screw_family"][held] == sf
        sm = group_metrics(data["group_key"][held][mask], labels[held][mask], held_scores[mask])
        per_screw[str(sf)] = {"spearman_median": sm.spearman_median, "top10_fraction_median": sm.top10_fraction_median}

    weights = out_dir / WEIGHTS_FILE
    state = {k: v.detach().contiguous() for k, v in model.state_dict().items()}
    save_file(state, str(weights), metadata={"network": json.dumps(cfg.network.to_dict())})
    model_name = name or out_dir.name
    families = sorted({str(f) for f in np.unique(data["family"]).tolist()})
    card: dict[str, Any] = {
        "name": model_name,
        "families": families,
        "data_dirs": [str(d) for d in data_dirs],
        "points": {"train": int((~held).sum()), "held_out": int(held.sum())},
        "cuboids": {"train": int(np.unique(keys[~held]).shape[0]), "held_out": int(np.unique(keys[held]).shape[0])},
        "network": cfg.network.to_dict(),
        "training": {k: v for k, v in cfg.to_dict().items() if k != "network"},
        "seed": cfg.seed,
        "epochs": cfg.epochs,
        "train_loss": kept["train_loss"],
        "held_out_loss": kept["held_out_loss"],
        "kept": {"rule": cfg.keep, "epoch": kept_epoch, "held_out_loss": kept["held_out_loss"]},
        "init": init_record,
        "weight_decay_form": weight_decay_form(cfg),
        "held_out_spearman_median": overall.spearman_median,
        "held_out_top10_fraction_median": overall.top10_fraction_median,
        "held_out_groups": overall.groups,
        "held_out_by_family": per_family,
        "held_out_by_screw_family": per_screw,
        "envelope": training_envelope(families).to_dict(),
        "curve": curve,
        "wall_s": time.perf_counter() - start_time,
        "torch": torch.__version__,
        "weights_file": WEIGHTS_FILE,
        "sha256": file_sha256(weights),
    }
    (out_dir / CARD_FILE).write_text(json.dumps(card, indent=2) + "\n")
    _plot_curve(out_dir / CURVE_FILE, curve, f"{model_name}: MSE per epoch", kept_epoch if cfg.keep == "best" else None)
    return TrainResult(out_dir, card, model)
