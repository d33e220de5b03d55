"""Strict input: frozen dataclasses from plain dicts (unknown keys rejected with the list of valid
ones), names checked against their valid choices, and argparse value checks."""

from __future__ import annotations

import dataclasses
import json
import math
import typing
from typing import Any, TypeVar

T = TypeVar("T")


def field_names(cls: type) -> list[str]:
    return [f.name for f in dataclasses.fields(cls)]


def check_keys(cls: type, data: dict[str, Any], where: str) -> None:
    """Raise ValueError if ``data`` has a key that is not a field of dataclass ``cls``."""
    valid = field_names(cls)
    unknown = sorted(set(data) - set(valid))
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; valid keys are {valid}")


def from_dict(cls: type[T], data: dict[str, Any], where: str | None = None) -> T:
    """Instantiate dataclass ``cls`` from ``data``; nested dataclass fields are built recursively."""
    where = where or cls.__name__
    if not isinstance(data, dict):
        raise ValueError(f"{where}: expected a mapping, got {type(data).__name__}")
    check_keys(cls, data, where)
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for name, value in data.items():
        hint = hints.get(name)
        if dataclasses.is_dataclass(hint) and isinstance(value, dict):
            value = from_dict(hint, value, f"{where}.{name}")
        kwargs[name] = value
    return cls(**kwargs)


def config_or_options(cls: type[T], config: T | None, options: dict[str, Any], where: str,
                      build: typing.Callable[..., T] | None = None) -> T:
    """``config`` itself, or ``cls`` built from keyword ``options`` (by ``build``, else ``cls(**options)``
    with unknown keys rejected); ValueError when both are given."""
    if config is not None and options:
        raise ValueError(f"{where}: pass either config= or {cls.__name__} options, not both (got {sorted(options)})")
    if config is not None:
        return config
    if build is not None:
        return build(**options)
    check_keys(cls, options, f"{where} options")
    return cls(**options)


def choice(value: str, choices: typing.Iterable[str], what: str) -> str:
    """Return ``value`` if it is one of ``choices``; otherwise raise ValueError listing them."""
    choices = list(choices)
    if value not in choices:
        raise ValueError(f"unknown {what} {value!r}; valid choices are {choices}")
    return value


def finite(value: float, what: str, *, above: float | None = None, at_least: float | None = None) -> float:
    """``value`` if it is a finite number, greater than ``above`` and at least ``at_least`` where given;
    otherwise a ValueError naming ``what`` (NaN and inf fail every comparison a plain ``<= 0`` check makes)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{what} must be a finite number, got {value!r}")
    if above is not None and not v > above:
        raise ValueError(f"{what} must be > {above}, got {value!r}")
    if at_least is not None and not v >= at_least:
        raise ValueError(f"{what} must be >= {at_least}, got {value!r}")
    return v


def positive_int(text: str) -> int:
    """An argparse ``type``: an integer >= 1."""
    import argparse

    v = int(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {v}")
    return v


def json_object(text: str, flag: str) -> dict[str, Any]:
    """``text`` parsed as a JSON object; a ValueError naming ``flag`` otherwise."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"{flag} is not JSON: {e}") from e
    if not isinstance(value, dict):
        raise ValueError(f"{flag} must be a JSON object, got {text!r}")
    return value
