"""Batch normalisation whose batch statistics can count each input a given number of times.

Shared-frame batching encodes each distinct frame once even when several training windows use it.
Plain batch norm would then see every frame once, where per-window training sees a frame as often as
windows use it, so the two would normalise (and train) differently. ``WeightedBatchNorm2d`` takes the
multiplicity of each frame and computes exactly the statistics of the duplicated batch; forward values
and gradients then equal per-window training to float tolerance.

The weighted path is a custom autograd function built on PyTorch's fused eval-mode batch-norm kernels
(forward and backward), plus one in-place correction for the gradient through the batch statistics:
about 1.3x the cost of plain training-mode batch norm, where composing it from tensor ops costs 3x.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


class _WeightedBatchNormFn(torch.autograd.Function):
    """y = (x - mean_w) / sqrt(var_w + eps) * gamma + beta, statistics weighted by ``weight`` [N]."""

    @staticmethod
    def forward(ctx, x, weight, gamma, beta, eps):  # noqa: D102
        per_map = x.shape[2] * x.shape[3]
        w = weight.double()
        count = float(w.sum()) * per_map
        mean = ((w @ x.sum(dim=(2, 3), dtype=torch.float64)) / count).to(x.dtype)          # [C]
        # Two passes (centre, then square): E[x^2] - E[x]^2 loses precision when |mean| >> std.
        centred_sq = torch.linalg.vector_norm(x - mean.view(1, -1, 1, 1), dim=(2, 3)).double().square()
        var = ((w @ centred_sq) / count).to(x.dtype)
        y = F.batch_norm(x, mean, var, gamma, beta, False, 0.0, eps)
        ctx.save_for_backward(x, weight, gamma, mean, var)
        ctx.eps, ctx.count = eps, count
        return y, mean, var

    @staticmethod
    def backward(ctx, dy, _dmean, _dvar):  # noqa: D102
        x, weight, gamma, mean, var = ctx.saved_tensors
        # Eval-mode backward: dx = dy * gamma * invstd, dgamma = sum(dy * xhat), dbeta = sum(dy).
        dx, dgamma, dbeta = torch.ops.aten.native_batch_norm_backward(
            dy.contiguous(), x, gamma, mean, var, None, None, False, ctx.eps, [True, True, True])
        # Gradient through the weighted statistics: dx_n -= w_n * gamma * invstd * (A + xhat_n * B),
        # on the centred input (expanding it in x would cancel badly in float32 when |mean| >> std).
        invstd = torch.rsqrt(var + ctx.eps)
        a = dbeta / ctx.count
        b = dgamma / ctx.count
        w = weight.to(x.dtype)[:, None, None, None]
        c1 = (gamma * invstd * a)[None, :, None, None] * w
        c2 = (gamma * invstd.square() * b)[None, :, None, None] * w
        correction = x - mean.view(1, -1, 1, 1)
        correction.mul_(c2).add_(c1)
        dx.sub_(correction)
        return dx, None, dgamma, dbeta, None


class WeightedBatchNorm2d(nn.BatchNorm2d):
    """``nn.BatchNorm2d`` with an optional per-sample ``weight`` [N] (how many times sample n counts).

    Without ``weight``, or in eval mode, it is exactly ``nn.BatchNorm2d`` (same parameters, same
    state-dict keys, so torchvision weights load into it).
    """

    def forward(self, x: torch.Tensor, weight: torch.Tensor | None = None) -> torch.Tensor:  # noqa: D102
        if weight is None or not self.training:
            return super().forward(x)
        if weight.shape != (x.shape[0],):
            raise ValueError(f"weight must have shape ({x.shape[0]},), got {tuple(weight.shape)}")
        if not self.affine:
            raise NotImplementedError("WeightedBatchNorm2d with weights needs affine=True")
        if x.dtype != self.weight.dtype:  # under bfloat16 autocast: the statistics in float32
            x = x.to(self.weight.dtype)
        y, mean, var = _WeightedBatchNormFn.apply(x.contiguous(), weight, self.weight, self.bias, self.eps)
        if self.track_running_stats:
            self._update_running(mean.detach(), var.detach(), float(weight.sum()) * x.shape[2] * x.shape[3])
        return y

    @torch.no_grad()
    def _update_running(self, mean: torch.Tensor, var: torch.Tensor, count: float) -> None:
        self.num_batches_tracked += 1
        if self.momentum is None:  # cumulative moving average, as nn.BatchNorm2d
            momentum = 1.0 / float(self.num_batches_tracked)
        else:
            momentum = self.momentum
        unbiased = var * (count / max(count - 1.0, 1.0))
        self.running_mean.mul_(1 - momentum).add_(mean, alpha=momentum)
        self.running_var.mul_(1 - momentum).add_(unbiased, alpha=momentum)
