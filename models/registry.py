"""Shipped weights: model cards, checksums, and loading a model by name for scoring.

Weights live in ``models/weights/NAME/`` as ``model.safetensors`` (no pickle) with ``card.json``;
the card records the sha256 of the weights, and :func:`load_model` refuses a file whose checksum
does not match. The planner loads :data:`DEFAULT_MODEL` unless told otherwise.
"""

from __future__ import annotations

import json
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from safetensors import safe_open
from safetensors.torch import load_file

from models.envelope import TrainingEnvelope
from models.names import DEFAULT_MODEL as DEFAULT_MODEL
from models.network import MetricNet, NetworkConfig, fuse_for_inference
from models.train import CARD_FILE, WEIGHTS_FILE, file_sha256
from screwmetric.errors import ScrewGraspError

WEIGHTS_DIR = Path(__file__).resolve().parent / "weights"

#: Per thread, the torch thread count last applied on it (:func:`_follow_process_threads`).
_THREAD_STATE = threading.local()


def _follow_process_threads() -> None:
    """Apply the process's torch thread count (``torch.get_num_threads()``) on the calling thread.

    ``torch.set_num_threads`` is process-wide for torch's own pool, but it reaches MKL (the matrix
    products) and OpenMP only on the thread that calls it. A service's request threads never
    called it: their products ran MKL on every core, whose OpenMP threads spin after each call,
    and a plan on such a thread cost 1.6 times its own CPU time (issue #13). Each thread applies it once.
    """
    threads = torch.get_num_threads()
    if getattr(_THREAD_STATE, "threads", None) != threads:
        torch.set_num_threads(threads)
        _THREAD_STATE.threads = threads


class ModelError(ScrewGraspError):
    """A model is unknown, or its weights are missing or do not match their card."""

    code = "model_error"


class ModelChecksumError(ModelError):
    """The weights' sha256 differs from the one in the model card."""

    code = "model_checksum_mismatch"


@dataclass(frozen=True)
class LoadedModel:
    """A shipped model ready to score.

    Attributes:
        name: Model name (its directory).
        card: The model card.
        module: Eval-mode network with BatchNorm folded into the linear layers.
    """

    name: str
    card: dict[str, Any]
    module: torch.nn.Module

    def score(self, features: NDArray[np.float32]) -> NDArray[np.float32]:
        """Scores in [0, 1] for (N, 12) float32 features ``[c_1, c_2, l, m]`` in {O}, shape (N,).

        Runs on the process's torch thread count whichever thread calls it (:func:`_follow_process_threads`).
        """
        _follow_process_threads()
        with torch.inference_mode():
            out: NDArray[np.float32] = self.module(torch.from_numpy(np.ascontiguousarray(features, np.float32))).numpy()
        return out


def available_models(weights_dir: Path = WEIGHTS_DIR) -> list[str]:
    """Names of the models with a card in ``weights_dir``, sorted."""
    return sorted(p.parent.name for p in weights_dir.glob(f"*/{CARD_FILE}"))


def load_card(name: str, weights_dir: Path = WEIGHTS_DIR) -> dict[str, Any]:
    """The model card of ``name``.

    Raises:
        ModelError: no such model.
    """
    path = weights_dir / name / CARD_FILE
    if not path.is_file():
        raise ModelError(
            f"unknown model {name!r}; available: {', '.join(available_models(weights_dir)) or 'none'}",
            field="model",
        )
    card: dict[str, Any] = json.loads(path.read_text())
    return card


def model_envelope(card: dict[str, Any]) -> TrainingEnvelope:
    """The training envelope a model card states (``card["envelope"]``, docs/network.md).

    Raises:
        ModelError: the card has no envelope.
    """
    data = card.get("envelope")
    if not isinstance(data, dict):
        raise ModelError(f"model {card.get('name')!r}: its card states no training envelope", field="model")
    return TrainingEnvelope.from_dict(data)


def load_model(name: str = DEFAULT_MODEL, weights_dir: Path = WEIGHTS_DIR) -> LoadedModel:
    """Load a shipped model after checking its weights against the card's sha256.

    Raises:
        ModelError: unknown model or missing weights.
        ModelChecksumError: the weights' checksum does not match the card.
    """
    card = load_card(name, weights_dir)
    weights = weights_dir / name / card.get("weights_file", WEIGHTS_FILE)
    if not weights.is_file():
        raise ModelError(f"model {name!r}: weights file {weights.name} is missing", field="model")
    digest = file_sha256(weights)
    if digest != card.get("sha256"):
        raise ModelChecksumError(
            f"model {name!r}: weights sha256 {digest[:12]}... does not match its card "
            f"({str(card.get('sha256'))[:12]}...); reinstall the weights or retrain",
            field="model",
        )
    with safe_open(str(weights), framework="pt") as handle:
        meta = handle.metadata() or {}
    config = NetworkConfig(**json.loads(meta.get("network", "{}")))
    net = MetricNet(config)
    net.load_state_dict(load_file(str(weights)))
    return LoadedModel(name, card, fuse_for_inference(net.eval()))
