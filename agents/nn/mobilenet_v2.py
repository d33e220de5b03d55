"""MobileNet-V2 (Sandler et al. 2018) in plain PyTorch, with a width multiplier and any input size.

The layer layout and the state-dict keys are those of ``torchvision.models.mobilenet_v2`` (``features.0``
is the stem, ``features.1`` .. ``features.17`` the 17 inverted-residual bottlenecks, ``features.18`` the
1x1 expansion to ``last_channel``), so ImageNet weights saved by torchvision load with
``load_pretrained``. torchvision itself is not needed (it does not import here).

Every batch norm is a ``WeightedBatchNorm2d``: ``forward(x, frame_weight)`` lets shared-frame batching
count each distinct frame as many times as the training windows use it (see that module).
"""

from __future__ import annotations

import os
from collections.abc import Mapping

import torch
from torch import nn

from agents.nn.weighted_batchnorm import WeightedBatchNorm2d
from vtg_gym.strict import finite

#: (expansion t, output channels c, repeats n, first stride s) of the 7 bottleneck stages: 17 blocks.
INVERTED_RESIDUAL_SETTING: tuple[tuple[int, int, int, int], ...] = (
    (1, 16, 1, 1),
    (6, 24, 2, 2),
    (6, 32, 3, 2),
    (6, 64, 4, 2),
    (6, 96, 3, 1),
    (6, 160, 3, 2),
    (6, 320, 1, 1),
)
STEM_CHANNELS = 32
LAST_CHANNELS = 1280


class PretrainedWeightsError(ValueError):
    """A pretrained-weights file cannot be loaded into this MobileNet-V2."""


def make_divisible(value: float, divisor: int = 8, min_value: int | None = None) -> int:
    """Round a channel count to a multiple of ``divisor`` without going more than 10% below it."""
    min_value = divisor if min_value is None else min_value
    new = max(min_value, int(value + divisor / 2) // divisor * divisor)
    if new < 0.9 * value:
        new += divisor
    return new


class ConvNormAct(nn.Sequential):
    """Conv2d -> batch norm -> optional ReLU6 (torchvision's ``Conv2dNormActivation``)."""

    def __init__(self, cin: int, cout: int, kernel: int = 3, stride: int = 1, groups: int = 1, act: bool = True):
        layers: list[nn.Module] = [
            nn.Conv2d(cin, cout, kernel, stride, (kernel - 1) // 2, groups=groups, bias=False),
            WeightedBatchNorm2d(cout),
        ]
        if act:
            layers.append(nn.ReLU6(inplace=True))
        super().__init__(*layers)

    def forward(self, x: torch.Tensor, frame_weight: torch.Tensor | None = None) -> torch.Tensor:  # noqa: D102
        x = self[1](self[0](x), frame_weight)
        return self[2](x) if len(self) > 2 else x


class InvertedResidual(nn.Module):
    """One bottleneck: 1x1 expansion, 3x3 depthwise, 1x1 linear projection; residual when shapes match."""

    def __init__(self, cin: int, cout: int, stride: int, expand_ratio: int):
        super().__init__()
        hidden = int(round(cin * expand_ratio))
        self.use_residual = stride == 1 and cin == cout
        layers: list[nn.Module] = []
        if expand_ratio != 1:
            layers.append(ConvNormAct(cin, hidden, kernel=1))
        layers += [
            ConvNormAct(hidden, hidden, stride=stride, groups=hidden),
            nn.Conv2d(hidden, cout, 1, 1, 0, bias=False),
            WeightedBatchNorm2d(cout),
        ]
        self.conv = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor, frame_weight: torch.Tensor | None = None) -> torch.Tensor:  # noqa: D102
        y = x
        for layer in self.conv:
            if isinstance(layer, (ConvNormAct, WeightedBatchNorm2d)):
                y = layer(y, frame_weight)
            else:
                y = layer(y)
        return x + y if self.use_residual else y


class MobileNetV2(nn.Module):
    """MobileNet-V2 feature trunk: image [N,3,H,W] -> feature map [N, last_channel, H/32, W/32].

    ``width_mult`` scales every layer's channels (torchvision's rule: the last layer keeps at least
    1280 channels). The classifier is not part of the trunk; ``pool`` gives the global-average vector.
    """

    def __init__(self, width_mult: float = 1.0, in_channels: int = 3):
        super().__init__()
        finite(width_mult, "width_mult", above=0.0)
        self.width_mult = width_mult
        cin = make_divisible(STEM_CHANNELS * width_mult)
        self.last_channel = make_divisible(LAST_CHANNELS * max(1.0, width_mult))
        blocks: list[nn.Module] = [ConvNormAct(in_channels, cin, stride=2)]
        stride = 2
        for t, c, n, s in INVERTED_RESIDUAL_SETTING:
            cout = make_divisible(c * width_mult)
            for i in range(n):
                blocks.append(InvertedResidual(cin, cout, s if i == 0 else 1, t))
                cin = cout
            stride *= s
            if stride == 8 and not hasattr(self, "tap_index"):
                #: the last block at stride 8 (before the next stage halves the map): forward_tapped's map
                self.tap_index, self.tap_channels = len(blocks) - 1, cout
        blocks.append(ConvNormAct(cin, self.last_channel, kernel=1))
        self.features = nn.Sequential(*blocks)
        self._init_weights()

    @property
    def num_bottlenecks(self) -> int:
        return sum(isinstance(m, InvertedResidual) for m in self.features)

    def _init_weights(self) -> None:
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out")
            elif isinstance(m, nn.BatchNorm2d):
                nn.init.ones_(m.weight)
                nn.init.zeros_(m.bias)

    def forward(self, x: torch.Tensor, frame_weight: torch.Tensor | None = None) -> torch.Tensor:  # noqa: D102
        for block in self.features:
            x = block(x, frame_weight)
        return x

    def forward_tapped(self, x: torch.Tensor,
                       frame_weight: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """(the final map [N, last_channel, H/32, W/32], the stride-8 map [N, tap_channels, H/8, W/8]
        after block ``tap_index``): a dense head can see detail the last map has pooled away."""
        tap = x
        for i, block in enumerate(self.features):
            x = block(x, frame_weight)
            if i == self.tap_index:
                tap = x
        return x, tap

    def pool(self, x: torch.Tensor, frame_weight: torch.Tensor | None = None) -> torch.Tensor:
        """Global-average-pooled features [N, last_channel]."""
        return self.forward(x, frame_weight).mean(dim=(2, 3))

    def load_pretrained(self, path: str | os.PathLike) -> None:
        """Load trunk weights from a file: a torchvision MobileNet-V2 state dict (``features.*`` keys;
        the classifier is ignored), optionally nested under ``state_dict`` or prefixed ``module.``.

        Raises ``PretrainedWeightsError`` naming missing keys or mismatched shapes (e.g. a file for a
        different ``width_mult``).
        """
        try:
            raw = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as e:  # noqa: BLE001 - any unreadable file gets the same clear message
            raise PretrainedWeightsError(f"cannot read pretrained weights {path}: {e}") from e
        if isinstance(raw, Mapping) and "state_dict" in raw and isinstance(raw["state_dict"], Mapping):
            raw = raw["state_dict"]
        if not isinstance(raw, Mapping):
            raise PretrainedWeightsError(f"{path} does not hold a state dict (got {type(raw).__name__})")
        state = {}
        for key, value in raw.items():
            key = key.removeprefix("module.")
            if key.startswith("features."):
                state[key] = value
        own = self.state_dict()
        missing = sorted(set(own) - set(state))
        if missing:
            raise PretrainedWeightsError(
                f"{path} lacks {len(missing)} MobileNet-V2 trunk tensors, e.g. {missing[:3]}; "
                "expected a torchvision mobilenet_v2 state dict")
        bad = [(k, tuple(state[k].shape), tuple(v.shape)) for k, v in own.items() if state[k].shape != v.shape]
        if bad:
            k, got, want = bad[0]
            raise PretrainedWeightsError(
                f"{path} does not fit width_mult={self.width_mult}: {len(bad)} tensors differ in shape, "
                f"e.g. {k} is {got}, this network has {want}")
        self.load_state_dict({k: state[k] for k in own})
