"""Append-only CSV logs that a resumed run trims back to its checkpoint, so rows are never doubled."""

from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Any

from vtg_gym.atomic import atomic_open


class CsvLog:
    def __init__(self, path: str | os.PathLike, fields: list[str]):
        self.path = Path(path)
        self.fields = fields
        if not self.path.exists():
            with open(self.path, "w", newline="") as f:
                csv.DictWriter(f, fields).writeheader()

    def append(self, row: dict[str, Any]) -> None:
        with open(self.path, "a", newline="") as f:
            csv.DictWriter(f, self.fields).writerow({k: _fmt(row.get(k, "")) for k in self.fields})

    def rows(self) -> list[dict[str, str]]:
        with open(self.path, newline="") as f:
            return list(csv.DictReader(f))

    def keep_until(self, key: str, value: float) -> None:
        """Drop rows whose ``key`` exceeds ``value`` (what was logged after the checkpoint resumed from)."""
        kept = [r for r in self.rows() if r.get(key, "") != "" and float(r[key]) <= value]
        with atomic_open(self.path, "w", newline="") as f:
            w = csv.DictWriter(f, self.fields)
            w.writeheader()
            w.writerows(kept)


def _fmt(v: Any) -> Any:
    return f"{v:.6g}" if isinstance(v, float) else v
