"""Layer blocks of the trajectory generators, as in the authors' released model."""

from __future__ import annotations

from collections.abc import Sequence

from torch import nn


def balance_module(out_dim: int = 128, in_dim: int = 3) -> nn.Sequential:
    """F_b: motion (x, y, v) -> ``out_dim``. The released model stacks Linear 3-32-64-128 with no
    activation between (an affine map, wide enough to balance the 512-d image features)."""
    return nn.Sequential(nn.Linear(in_dim, 32), nn.Linear(32, 64), nn.Linear(64, out_dim))


def mlp(in_dim: int, widths: Sequence[int], out_dim: int, softmax: bool = False) -> nn.Sequential:
    """Linear -> BatchNorm1d -> ReLU for each hidden width, then Linear to ``out_dim``; with ``softmax``
    the output gets BatchNorm1d and a softmax, as the released attention layer."""
    layers: list[nn.Module] = []
    d = in_dim
    for w in widths:
        layers += [nn.Linear(d, w), nn.BatchNorm1d(w), nn.ReLU(inplace=True)]
        d = w
    layers.append(nn.Linear(d, out_dim))
    if softmax:
        layers += [nn.BatchNorm1d(out_dim), nn.Softmax(dim=1)]
    return nn.Sequential(*layers)
