"""An inference-only copy of a ``FrameEncoder``: batch norms folded, channels-last, oneDNN-fused.

    encoder = FusedFrameEncoder(model.branches[b].encoder, model.image_norm)
    features = encoder(frames)        # uint8 or [0,1] float [F,3,H,W] -> [F, feature_dim]

The same features as ``model.encode(b, frames)`` in eval mode, up to float rounding (about 1e-5).
The folded trunk is traced and frozen with TorchScript and run with PyTorch's oneDNN Graph fuser
(``torch.jit.enable_onednn_fusion``), which fuses each convolution with its ReLU6 and residual add:
on one core at 64x144 it encodes a frame in about a third of the model's time
(``python -m experiments.bench_driving --fused``). The fuser is switched on only around its own
calls, so other TorchScript code in the process is not affected. Frames go through one at a time,
so the graph is compiled once, for one frame, when the encoder is built.
"""

from __future__ import annotations

import warnings
from contextlib import contextmanager

import torch
from torch import nn

from agents.nn.fold import fold_conv_bn
from agents.nn.frame_encoder import FrameEncoder
from agents.nn.mobilenet_v2 import ConvNormAct, InvertedResidual
from agents.nn.normalizer import ImageStandardizer


class _Block(nn.Module):
    """A folded trunk block: its layers in order, plus the residual where the original had one."""

    def __init__(self, layers: list[nn.Module], residual: bool):
        super().__init__()
        self.body = nn.Sequential(*layers)
        self.residual = residual

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # noqa: D102
        y = self.body(x)
        return x + y if self.residual else y


def _fold_conv_norm_act(block: ConvNormAct) -> list[nn.Module]:
    layers: list[nn.Module] = [fold_conv_bn(block[0], block[1])]
    if len(block) > 2:
        layers.append(nn.ReLU6(inplace=True))
    return layers


def _fold_block(block: nn.Module) -> _Block:
    if isinstance(block, ConvNormAct):
        return _Block(_fold_conv_norm_act(block), residual=False)
    if not isinstance(block, InvertedResidual):
        raise TypeError(f"cannot fold a {type(block).__name__} trunk block")
    layers: list[nn.Module] = []
    parts = list(block.conv)
    while parts:
        part = parts.pop(0)
        if isinstance(part, ConvNormAct):
            layers += _fold_conv_norm_act(part)
        else:  # the linear 1x1 projection and its batch norm
            layers.append(fold_conv_bn(part, parts.pop(0)))
    return _Block(layers, block.use_residual)


class _Trunk(nn.Module):
    """The folded trunk + global average pool + the encoder's FC: standardised images -> features."""

    def __init__(self, encoder: FrameEncoder):
        super().__init__()
        self.trunk = nn.Sequential(*(_fold_block(b) for b in encoder.trunk.features))
        self.fc = nn.Linear(encoder.fc.in_features, encoder.fc.out_features)
        self.fc.load_state_dict({k: v.float() for k, v in encoder.fc.state_dict().items()})

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # noqa: D102
        return self.fc(self.trunk(x).mean(dim=(2, 3)))


@contextmanager
def quiet_torchscript():
    """TorchScript (``torch.jit``) warns on each call that it is deprecated in favour of
    ``torch.compile``, which needs a C++ toolchain and minutes here; it still works, so say it once
    in the docs instead of on every agent's construction."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=DeprecationWarning, module=r"torch\.jit")
        warnings.filterwarnings("ignore", message=".*onednn.*", category=UserWarning)
        yield


@contextmanager
def _onednn_fusion():
    before = torch.jit.onednn_fusion_enabled()
    torch.jit.enable_onednn_fusion(True)
    try:
        yield
    finally:
        torch.jit.enable_onednn_fusion(before)


class FusedFrameEncoder:
    """Frames [F,3,H,W] (uint8, or float in [0,1]) -> features [F, feature_dim], inference only."""

    def __init__(self, encoder: FrameEncoder, image_norm: ImageStandardizer, height: int, width: int):
        self.mean = image_norm.mean.detach().float().view(1, 3, 1, 1).clone()
        self.std = image_norm.std.detach().float().view(1, 3, 1, 1).clone()
        net = _Trunk(encoder).eval().to(memory_format=torch.channels_last)
        example = torch.zeros(1, 3, height, width).contiguous(memory_format=torch.channels_last)
        with torch.no_grad(), quiet_torchscript():
            self.net = torch.jit.freeze(torch.jit.trace(net, example))
        for _ in range(3):  # TorchScript profiles two calls, then compiles the fused graph
            self._run(example)

    def _run(self, x: torch.Tensor) -> torch.Tensor:
        with torch.no_grad(), _onednn_fusion(), quiet_torchscript():
            return self.net(x)

    def __call__(self, frames: torch.Tensor) -> torch.Tensor:
        x = frames.float().div_(255.0) if frames.dtype == torch.uint8 else frames.float()
        x = ((x - self.mean) / self.std).contiguous(memory_format=torch.channels_last)
        # One frame at a time: the fused graph is compiled per input shape (about 0.1 s each), and a
        # step encodes one frame (a command switch up to 12, about as fast one by one as batched).
        return torch.cat([self._run(x[i:i + 1]) for i in range(x.shape[0])])
