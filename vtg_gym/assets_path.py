"""Where the packaged assets (town specs, vehicle URDFs) live, in a checkout or after ``pip install``."""

from __future__ import annotations

from pathlib import Path

ASSETS_DIR = Path(__file__).resolve().parent / "assets"


def asset(*parts: str) -> Path:
    """Path of a packaged asset; raises FileNotFoundError naming it if it is missing."""
    path = ASSETS_DIR.joinpath(*parts)
    if not path.exists():
        raise FileNotFoundError(f"vtg_gym asset not found: {path} (is the package installed with its data files?)")
    return path
