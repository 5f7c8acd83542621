"""The metric network: an MLP from a contact pair and a task screw to a grasp score in [0, 1].

The paper's architecture (DESIGN.md section 5): 8 hidden layers with BatchNorm and ReLU, skip
connections, the 12-number Plücker input ``[c_1, c_2, l, m]`` and a sigmoid output. Ours:

    z   = (x - feature_mean) / feature_std            (fixed, from the training data)
    h_1 = relu(bn_1(W_1 z))
    h_k = relu(bn_k(W_k h_{k-1})) + h_{k-2}   for k = 3, 5, 7   (skip every two layers)
    h_k = relu(bn_k(W_k h_{k-1}))             for k = 2, 4, 6, 8
    y   = sigmoid(w_out . h_8 + b_out)

The input standardisation is stored with the weights (buffers), so a checkpoint is
self-contained. Widths are ours (docs/network.md says why 64).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

N_FEATURES = 12


@dataclass(frozen=True)
class NetworkConfig:
    """Architecture hyper-parameters.

    Attributes:
        width: Units per hidden layer.
        depth: Number of hidden layers (8 in the paper).
        skip_every: A skip connection adds ``h_{k-skip_every}`` to ``h_k``.
    """

    width: int = 64
    depth: int = 8
    skip_every: int = 2

    def to_dict(self) -> dict[str, int]:
        """Plain-JSON form."""
        return asdict(self)


class MetricNet(nn.Module):
    """MLP with BatchNorm, ReLU and skip connections; output in [0, 1].

    Args:
        config: Architecture.
    """

    feature_mean: torch.Tensor
    feature_std: torch.Tensor

    def __init__(self, config: NetworkConfig | None = None) -> None:
        super().__init__()
        self.config = config or NetworkConfig()
        w, depth = self.config.width, self.config.depth
        self.register_buffer("feature_mean", torch.zeros(N_FEATURES))
        self.register_buffer("feature_std", torch.ones(N_FEATURES))
        self.linears = nn.ModuleList([nn.Linear(N_FEATURES if k == 0 else w, w) for k in range(depth)])
        self.norms = nn.ModuleList([nn.BatchNorm1d(w) for _ in range(depth)])
        self.head = nn.Linear(w, 1)

    def set_standardisation(self, mean: NDArray[np.floating[Any]], std: NDArray[np.floating[Any]]) -> None:
        """Fix the input standardisation (per-feature mean and std of the training inputs)."""
        safe = np.where(np.asarray(std) > 1e-8, std, 1.0)
        self.feature_mean.copy_(torch.as_tensor(np.asarray(mean), dtype=torch.float32))
        self.feature_std.copy_(torch.as_tensor(safe, dtype=torch.float32))

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        """Scores for a batch.

        Args:
            features: Shape (B, 12), float32, ``[c_1, c_2, l, m]`` in {O} (metres).

        Returns:
            Shape (B,), in [0, 1].
        """
        h = (features - self.feature_mean) / self.feature_std
        history: list[torch.Tensor] = []
        for k, (linear, norm) in enumerate(zip(self.linears, self.norms, strict=True)):
            h = torch.relu(norm(linear(h)))
            skip = self.config.skip_every
            if k >= skip and (k - skip) % skip == 0:
                h = h + history[k - skip]
            history.append(h)
        return torch.sigmoid(self.head(h)).squeeze(-1)


def fuse_for_inference(model: MetricNet) -> nn.Module:
    """An equivalent eval-mode module with each BatchNorm folded into its Linear layer.

    ``bn(W x + b) = (g / s) * (W x + b - mu) + beta`` is one affine map, and so is the input
    standardisation, so inference runs 9 fused multiply-adds (``addmm``) and nothing else. Equal to
    ``model.eval()`` to ~1e-6. Call it under ``torch.inference_mode()``.
    """
    return _FusedMetricNet(model)


class _FusedMetricNet(nn.Module):
    """Inference form: BatchNorm and the input standardisation folded into the linear layers.

    Layer k computes ``relu(h W_k^T + b_k)`` with one ``addmm``; the first layer absorbs
    ``(x - mean) / std``. Gradients are not supported (use :class:`MetricNet` to train).
    """

    def __init__(self, model: MetricNet) -> None:
        super().__init__()
        model = model.eval()
        self.skip = model.config.skip_every
        weights, biases = [], []
        with torch.no_grad():
            for k, (linear, norm) in enumerate(zip(model.linears, model.norms, strict=True)):
                assert isinstance(linear, nn.Linear) and isinstance(norm, nn.BatchNorm1d)
                assert norm.running_var is not None and norm.running_mean is not None
                scale = norm.weight / torch.sqrt(norm.running_var + norm.eps)
                w = linear.weight * scale[:, None]
                b = (linear.bias - norm.running_mean) * scale + norm.bias
                if k == 0:  # fold (x - mean) / std
                    w = w / model.feature_std
                    b = b - w @ model.feature_mean
                weights.append(w.t().contiguous())
                biases.append(b.clone())
            self.head_weight = model.head.weight.detach().t().contiguous()
            self.head_bias = model.head.bias.detach().clone()
        self.weights = weights
        self.biases = biases
        self.eval()

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        h = features
        history: list[torch.Tensor] = []
        for k, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            h = torch.addmm(b, h, w).relu_()
            if k >= self.skip and (k - self.skip) % self.skip == 0:
                h = h.add_(history[k - self.skip])
            history.append(h)
        return torch.sigmoid(torch.addmm(self.head_bias, h, self.head_weight)).squeeze(-1)
