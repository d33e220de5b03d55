"""Where an experiment's results go: ``NAME.md`` (what it printed) and ``NAME.json`` (its numbers)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any


def write_results(out: str | Path, name: str, text: str, data: Any) -> None:
    """Write ``text`` to ``out/name.md`` and ``data`` to ``out/name.json``, creating ``out``."""
    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    (d / f"{name}.md").write_text(text)
    (d / f"{name}.json").write_text(json.dumps(data, indent=2))
