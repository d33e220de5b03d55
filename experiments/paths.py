"""Paths as committed results show them."""

from __future__ import annotations

from pathlib import Path


def portable(path: str | Path) -> str:
    """``path`` with the home directory as ``~`` (no machine paths in committed results)."""
    try:
        return "~/" + str(Path(path).expanduser().resolve().relative_to(Path.home()))
    except ValueError:
        return str(path)
