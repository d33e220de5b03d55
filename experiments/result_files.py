"""Where an experiment's results go: ``NAME.md`` (what it printed) and ``NAME.json`` (its numbers), and the
command line of the studies that write them."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any, Callable


def write_results(out: str | Path, name: str, text: str, data: Any) -> None:
    """Write ``text`` to ``out/name.md`` and ``data`` to ``out/name.json``, creating ``out``."""
    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    (d / f"{name}.md").write_text(text)
    (d / f"{name}.json").write_text(json.dumps(data, indent=2))


def report_main(config_cls: type, argv: list[str] | None, prog: str, name: str,
                compute: Callable[[Any], Any], render: Callable[[Any, Any], str]) -> int:
    """The command line of a study that reads runs and writes a report: parse ``config_cls`` from ``argv``
    (its fields' docs are the ``--help``), ``result = compute(cfg)``, print ``render(result, cfg)`` and, when
    ``cfg.out`` is set, write it to ``out/NAME.md`` and the result to ``out/NAME.json``. Bad input (a
    ``ValueError`` from the config or ``compute``) prints ``error: ...`` and returns 2."""
    from agents.dataclass_cli import parse

    try:
        cfg = parse(config_cls, argv, prog=prog)
        result = compute(cfg)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    text = render(result, cfg)
    print(text)
    if cfg.out:
        write_results(cfg.out, name, text, result)
    return 0
