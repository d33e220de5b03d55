"""Command lines from dataclasses: each field is a ``--flag`` whose help is the field's docstring.

A field documents itself with a string literal right below it (the attribute-docstring convention
tyro and cleanrl use)::

    @dataclass
    class Config:
        lr: float = 1e-4
        \"\"\"Adam learning rate.\"\"\"

Types: ``int``, ``float``, ``str``, ``bool`` (``--flag`` / ``--no-flag``), ``Literal[...]`` (choices),
``tuple[T, ...]`` and fixed-length tuples (several values). ``field(metadata={"choices": f})`` gives a
field choices computed at parse time (``f`` a callable returning a list), e.g. a registry's names.
A field without default is a required flag. Bad values and unknown flags are argparse errors that name
the flag and, for choices, the valid values; ``__post_init__`` ValueErrors are reported the same way.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import textwrap
import typing
from collections.abc import Sequence
from typing import Any, Literal, TypeVar

T = TypeVar("T")


def field_docs(cls: type) -> dict[str, str]:
    """Attribute docstrings of a dataclass and its dataclass bases, by field name."""
    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if not dataclasses.is_dataclass(klass):
            continue
        try:
            tree = ast.parse(textwrap.dedent(inspect.getsource(klass)))
        except (OSError, TypeError, SyntaxError):
            continue
        body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
        for node, nxt in zip(body, body[1:]):
            if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                    and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant)
                    and isinstance(nxt.value.value, str)):
                docs[node.target.id] = " ".join(nxt.value.value.split())
    return docs


def flag_name(field_name: str) -> str:
    return "--" + field_name.replace("_", "-")


def _default(f: dataclasses.Field) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
        return f.default_factory()  # type: ignore[misc]
    return dataclasses.MISSING


def _argument_kwargs(tp: Any, f: dataclasses.Field) -> dict[str, Any]:
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if "choices" in f.metadata:
        choices = f.metadata["choices"]
        choices = list(choices() if callable(choices) else choices)
        return {"type": str, "choices": choices, "metavar": "{" + ",".join(map(str, choices)) + "}"}
    if tp is bool:
        return {"action": argparse.BooleanOptionalAction}
    if origin is Literal:
        return {"type": type(args[0]), "choices": list(args)}
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return {"type": args[0], "nargs": "+"}
        if len(set(args)) != 1:
            raise TypeError(f"field {f.name}: tuples of mixed types are not supported")
        return {"type": args[0], "nargs": len(args)}
    if tp in (int, float, str):
        return {"type": tp}
    raise TypeError(f"field {f.name}: type {tp!r} is not supported on the command line")


def add_dataclass_arguments(parser: argparse.ArgumentParser | argparse._ArgumentGroup, cls: type,
                            defaults: dict[str, Any] | None = None) -> list[str]:
    """Add one flag per init field of dataclass ``cls``; returns the field names added."""
    hints = typing.get_type_hints(cls)
    docs = field_docs(cls)
    defaults = defaults or {}
    names = []
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        kwargs = _argument_kwargs(hints[f.name], f)
        default = defaults.get(f.name, _default(f))
        help_text = docs.get(f.name, "")
        if default is dataclasses.MISSING:
            kwargs["required"] = True
        else:
            kwargs["default"] = list(default) if isinstance(default, tuple) else default
            shown = " ".join(map(str, default)) if isinstance(default, tuple) else default
            help_text += f" (default: {shown})" if help_text else f"(default: {shown})"
        parser.add_argument(flag_name(f.name), dest=f.name, help=help_text.replace("%", "%%"), **kwargs)
        names.append(f.name)
    return names


def build(cls: type[T], namespace: argparse.Namespace | dict[str, Any], parser: argparse.ArgumentParser | None = None) -> T:
    """Construct ``cls`` from parsed values (lists become tuples); a ValueError from the dataclass
    becomes ``parser.error`` (exit status 2 with the message) when a parser is given."""
    values = vars(namespace) if isinstance(namespace, argparse.Namespace) else dict(namespace)
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for f in dataclasses.fields(cls):
        if f.init and f.name in values:
            v = values[f.name]
            if typing.get_origin(hints[f.name]) is tuple and isinstance(v, list):
                v = tuple(v)
            kwargs[f.name] = v
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as e:
        if parser is None:
            raise
        parser.error(str(e))
        raise  # unreachable: parser.error exits


def parse(cls: type[T], argv: Sequence[str] | None = None, prog: str | None = None,
          description: str | None = None) -> T:
    """Parse ``argv`` into a ``cls`` instance (``--help`` lists the fields and their docs)."""
    parser = argparse.ArgumentParser(prog=prog, description=description or (cls.__doc__ or "").strip())
    add_dataclass_arguments(parser, cls)
    return build(cls, parser.parse_args(argv), parser)


def as_dict(obj: Any) -> dict[str, Any]:
    """A dataclass as a dict of plain values (tuples become lists), for JSON and checkpoints."""
    def plain(v: Any) -> Any:
        if isinstance(v, tuple | list):
            return [plain(x) for x in v]
        return v
    return {f.name: plain(getattr(obj, f.name)) for f in dataclasses.fields(obj) if f.init}


def from_dict(cls: type[T], values: dict[str, Any], what: str = "config") -> T:
    """Rebuild a dataclass from ``as_dict`` output; unknown keys are an error naming the valid ones."""
    init_fields = {f.name for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(values) - init_fields)
    if unknown:
        raise ValueError(f"{what}: unknown keys {unknown} for {cls.__name__}; valid keys: {sorted(init_fields)}")
    return build(cls, values)
