"""``screwgrasp train``: fit the metric network to SOCP labels, held out by cuboid.

The held-out split is by cuboid, never by point: pairs of one cuboid are strongly correlated, so a
point split would measure memorisation. Every epoch reports the training loss (mean over batches)
and the held-out loss (eval mode); the run ends with held-out ranking metrics per group
(:mod:`models.metrics`), overall and per data family, and writes the weights (safetensors), the
model card (JSON) and the loss curve (PNG).
"""

from __future__ import annotations

import hashlib
import json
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
from models.envelope import TrainingEnvelope
from models.features import FEATURE_NAMES
from models.metrics import group_metrics
from models.network import MetricNet, NetworkConfig
from screwmetric.errors import InvalidInputError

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
    """

    optimizer: Literal["sgd", "adam"] = "sgd"
    lr: float = 1e-3
    momentum: float = 0.9
    epochs: int = 150
    batch_size: int = 150
    held_out_fraction: float = 0.2
    seed: int = 0
    network: NetworkConfig = field(default_factory=NetworkConfig)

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


def training_envelope(families: Sequence[str]) -> TrainingEnvelope:
    """The envelope of a network trained on data ``families``: their box ranges and screw families.

    The union of each family's ``(extents_low, extents_high)`` (:data:`models.data.chunks.FAMILY_SPECS`)
    and of their screw families (``pivot`` for v1, the eight v2 screws for v2 and v3); the card's
    ``envelope`` is its :meth:`~models.envelope.TrainingEnvelope.to_dict`.

    Raises:
        InvalidInputError: no family, or an unknown one.
    """
    if not families:
        raise InvalidInputError("a training envelope needs at least one data family", field="families")
    specs = [family_spec(f) for f in families]
    screws = [s for f in families for s in family_screw_families(f)]
    return TrainingEnvelope.from_box_ranges([(spec.extents_low, spec.extents_high) for spec in specs], screws)


def _plot_curve(path: Path, curve: list[dict[str, float]], title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    epochs = [c["epoch"] for c in curve]
    fig, ax = plt.subplots(figsize=(6, 4), dpi=110)
    ax.plot(epochs, [c["train_loss"] for c in curve], label="train")
    ax.plot(epochs, [c["held_out_loss"] for c in curve], label="held-out cuboids")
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
) -> TrainResult:
    """Train a metric network on one or more datasets.

    Args:
        data_dirs: Dataset directories from ``screwgrasp datagen``.
        out: Output directory (created): ``model.safetensors``, ``card.json``, ``loss_curve.png``.
        config: Hyper-parameters (the paper's defaults when ``None``).
        name: Model name for the card (default: the output directory's name).
        progress: Show a progress bar over epochs.

    Returns:
        The trained model and its card.

    Raises:
        InvalidInputError: no data, or fewer than two cuboids.
    """
    cfg = config or TrainConfig()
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
    if cfg.optimizer == "adam":
        optimiser: torch.optim.Optimizer = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    else:
        optimiser = torch.optim.SGD(model.parameters(), lr=cfg.lr, momentum=cfg.momentum)
    loss_fn = torch.nn.MSELoss()
    generator = torch.Generator().manual_seed(cfg.seed)
    curve: list[dict[str, float]] = []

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
        bar.set_postfix(train=f"{curve[-1]['train_loss']:.4f}", held_out=f"{held_loss:.4f}")
    bar.close()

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
        "train_loss": curve[-1]["train_loss"],
        "held_out_loss": curve[-1]["held_out_loss"],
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
    _plot_curve(out_dir / CURVE_FILE, curve, f"{model_name}: MSE per epoch")
    return TrainResult(out_dir, card, model)
