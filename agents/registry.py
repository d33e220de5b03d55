"""The model registry: every trainable agent by name, with its config class, builder and task.

``python -m agents.train --model NAME`` and checkpoint loading both look models up here. The built-in
models are one literal table (``_models``, rl-zoo3's ``ALGOS`` style); a model of your own is one
``register`` call, not a branch in a factory.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from torch import nn


class UnknownModelError(KeyError):
    """A model name that is not in the registry."""

    def __str__(self) -> str:  # KeyError would quote the whole message
        return str(self.args[0])


@dataclass(frozen=True)
class ModelSpec:
    """One registered model.

    ``task`` names how samples are built and scored (``agents.train.tasks.TRAINING_TASKS``; not the benchmark's ``vtg_gym.benchmark.tasks.TASKS``): "trajectory" for
    windowed trajectory models, "control" for single-frame control models. ``samples`` names which
    steps are training samples (``agents.train.tasks.SAMPLE_SELECTIONS``).
    """

    name: str
    summary: str
    config_cls: type
    build: Callable[[Any], nn.Module]
    task: str
    samples: str

    def make(self, config: Any | None = None) -> nn.Module:
        cfg = self.config_cls() if config is None else config
        if not isinstance(cfg, self.config_cls):
            raise TypeError(f"model {self.name!r} takes a {self.config_cls.__name__}, got {type(cfg).__name__}")
        return self.build(cfg)


def _models() -> dict[str, ModelSpec]:
    """The built-in models, one literal table (imported on first use: the model modules import torch)."""
    from agents.baselines import CnnFc, CnnFcConfig, CnnLstm, CnnLstmConfig, CnnStateFc, CnnStateFcConfig
    from agents.cilrs import CILRS, CILRSConfig
    from agents.frame_planner import FramePlanner, FramePlannerConfig
    from agents.vtgnet import M0, M1, M2, M3, VTGNet, VTGNetConfig

    return {s.name: s for s in (
        ModelSpec("vtgnet", "VTGNet (M0): attention, 3-layer LSTM, trajectory + uncertainty",
                  VTGNetConfig, lambda c: VTGNet(c, M0), "trajectory", "trajectory"),
        ModelSpec("cnn_fc", "CNN-FC baseline: 12 frame features -> FC", CnnFcConfig, CnnFc,
                  "trajectory", "trajectory"),
        ModelSpec("cnn_lstm", "CNN-LSTM baseline: 12 frame features -> 3-layer LSTM -> FC",
                  CnnLstmConfig, CnnLstm, "trajectory", "trajectory"),
        ModelSpec("cnnstate_fc", "CNNState-FC baseline: frame and motion features -> FC",
                  CnnStateFcConfig, CnnStateFc, "trajectory", "trajectory"),
        ModelSpec("m1", "ablation M1: VTGNet without uncertainty", VTGNetConfig,
                  lambda c: VTGNet(c, M1), "trajectory", "trajectory"),
        ModelSpec("m2", "ablation M2: M1 without attention", VTGNetConfig,
                  lambda c: VTGNet(c, M2), "trajectory", "trajectory"),
        ModelSpec("m3", "ablation M3: M2 with separate LSTMs for images and motion", VTGNetConfig,
                  lambda c: VTGNet(c, M3), "trajectory", "trajectory"),
        ModelSpec("cilrs", "CILRS: image + speed -> control per command; noise-free samples only",
                  CILRSConfig, CILRS, "control", "noise_free"),
        ModelSpec("cilrs_pp", "CILRS++: CILRS trained on all samples incl. recovery (expert labels)",
                  CILRSConfig, CILRS, "control", "all"),
        ModelSpec("frame_planner", "frame planner: one frame + speed + command -> the expert's plan and lane "
                  "pose; pretrains the frame encoder (--init-encoder)", FramePlannerConfig, FramePlanner,
                  "frame", "plan"),
    )}


_REGISTRY: dict[str, ModelSpec] = {}  # the built-in table, then any model a user registers


def _table() -> dict[str, ModelSpec]:
    if not _REGISTRY:
        _REGISTRY.update(_models())
    return _REGISTRY


def register(spec: ModelSpec) -> ModelSpec:
    """Add a model of your own (the built-in ones are in ``_models``)."""
    table = _table()
    if spec.name in table:
        raise ValueError(f"model {spec.name!r} is already registered")
    table[spec.name] = spec
    return spec


def names() -> list[str]:
    return list(_table())


def get(name: str) -> ModelSpec:
    table = _table()
    if name not in table:
        raise UnknownModelError(f"unknown model {name!r}; valid models: {', '.join(table)}")
    return table[name]
