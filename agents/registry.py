"""The model registry: every trainable agent by name, with its config class, builder and task.

``python -m agents.train --model NAME`` and checkpoint loading both look models up here; adding a
model is one ``register`` call, not a branch in a factory.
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

    ``task`` names how samples are built and scored (``agents.train.tasks.TASKS``): "trajectory" for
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


_REGISTRY: dict[str, ModelSpec] = {}
_BUILTIN_LOADED = False


def register(spec: ModelSpec) -> ModelSpec:
    if spec.name in _REGISTRY:
        raise ValueError(f"model {spec.name!r} is already registered")
    _REGISTRY[spec.name] = spec
    return spec


def names() -> list[str]:
    _load_builtin()
    return list(_REGISTRY)


def get(name: str) -> ModelSpec:
    _load_builtin()
    if name not in _REGISTRY:
        raise UnknownModelError(f"unknown model {name!r}; valid models: {', '.join(_REGISTRY)}")
    return _REGISTRY[name]


def _load_builtin() -> None:
    global _BUILTIN_LOADED
    if not _BUILTIN_LOADED:
        _BUILTIN_LOADED = True
        import agents.zoo  # noqa: F401  (registers the built-in models)
