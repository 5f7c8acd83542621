"""An independent reading of the metric network: its equations (models/network.py docstring) in numpy.

    z   = (x - feature_mean) / feature_std
    h_k = relu(bn_k(W_k h_{k-1}))  (+ h_{k-2} for k = 3, 5, 7, one-based)
    y   = sigmoid(w_out . h_8 + b_out)

with BatchNorm in eval mode, ``bn(a) = gamma (a - running_mean) / sqrt(running_var + eps) + beta``,
computed in float64 from a state dict (torch's or safetensors'), without torch.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

BN_EPS = 1e-5  # torch.nn.BatchNorm1d's default


def numpy_scores(state: Mapping[str, np.ndarray], features: np.ndarray, depth: int = 8, skip: int = 2) -> np.ndarray:
    """Scores of (N, 12) features, shape (N,), from the network's parameters alone."""
    p = {k: np.asarray(v, dtype=np.float64) for k, v in state.items()}
    h = (np.asarray(features, dtype=np.float64) - p["feature_mean"]) / p["feature_std"]
    history: list[np.ndarray] = []
    for k in range(depth):
        a = h @ p[f"linears.{k}.weight"].T + p[f"linears.{k}.bias"]
        a = (a - p[f"norms.{k}.running_mean"]) / np.sqrt(p[f"norms.{k}.running_var"] + BN_EPS)
        h = np.maximum(a * p[f"norms.{k}.weight"] + p[f"norms.{k}.bias"], 0.0)
        if k >= skip and k % skip == 0:
            h = h + history[k - skip]
        history.append(h)
    logit = h @ p["head.weight"][0] + p["head.bias"][0]
    return 1.0 / (1.0 + np.exp(-logit))
