"""Folding eval-mode batch norms into the layer before them, for inference-only copies of a network.

In eval mode a batch norm is the affine map ``y = (x - running_mean) / sqrt(running_var + eps) * gamma
+ beta``, so a Conv2d or Linear followed by one is a single Conv2d or Linear with a bias. The folded
copy computes the same values up to float rounding; it cannot train (the statistics are frozen in).
"""

from __future__ import annotations

import torch
from torch import nn


def batchnorm_scale_shift(bn: nn.modules.batchnorm._BatchNorm) -> tuple[torch.Tensor, torch.Tensor]:
    """(scale [C], shift [C]) with ``bn(x) == x * scale + shift`` in eval mode (float32)."""
    if bn.running_mean is None or bn.running_var is None:
        raise ValueError(f"{type(bn).__name__} keeps no running statistics (track_running_stats=False): "
                         "it cannot be folded")
    mean = bn.running_mean.detach().float()
    scale = torch.rsqrt(bn.running_var.detach().float() + bn.eps)
    if bn.affine:
        scale = scale * bn.weight.detach().float()
    shift = -mean * scale
    if bn.affine:
        shift = shift + bn.bias.detach().float()
    return scale, shift


def fold_conv_bn(conv: nn.Conv2d, bn: nn.modules.batchnorm._BatchNorm) -> nn.Conv2d:
    """A Conv2d (with bias) equal to ``bn(conv(x))`` in eval mode."""
    scale, shift = batchnorm_scale_shift(bn)
    out = nn.Conv2d(conv.in_channels, conv.out_channels, conv.kernel_size, conv.stride, conv.padding,
                    conv.dilation, conv.groups, bias=True, padding_mode=conv.padding_mode)
    bias = conv.bias.detach().float() if conv.bias is not None else torch.zeros(conv.out_channels)
    with torch.no_grad():
        out.weight.copy_(conv.weight.detach().float() * scale.view(-1, 1, 1, 1))
        out.bias.copy_(bias * scale + shift)
    return out


def fold_linear_bn(linear: nn.Linear, bn: nn.modules.batchnorm._BatchNorm | None = None
                   ) -> tuple[torch.Tensor, torch.Tensor]:
    """(weight [out,in], bias [out]) of the affine map ``bn(linear(x))`` (``linear(x)`` without bn)."""
    weight = linear.weight.detach().float()
    bias = linear.bias.detach().float() if linear.bias is not None else torch.zeros(linear.out_features)
    if bn is None:
        return weight.clone(), bias.clone()
    scale, shift = batchnorm_scale_shift(bn)
    return weight * scale[:, None], bias * scale + shift


def compose_linears(layers: list[nn.Linear]) -> tuple[torch.Tensor, torch.Tensor]:
    """(weight, bias) of a chain of Linear layers with no activation between them."""
    weight, bias = fold_linear_bn(layers[0])
    for layer in layers[1:]:
        w, b = fold_linear_bn(layer)
        weight, bias = w @ weight, w @ bias + b
    return weight, bias
