"""Where the assets (town specs, vehicle URDFs) live: the top-level ``assets/`` of a source checkout
(editable install or none), or ``vtg_gym/assets/`` inside an installed wheel (``setup.py`` maps it)."""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent
#: The wheel's copy when there is one, else the checkout's top-level folder.
ASSETS_DIR = _PACKAGE / "assets" if (_PACKAGE / "assets").is_dir() else _PACKAGE.parent / "assets"


def asset(*parts: str) -> Path:
    """Path of a packaged asset; raises FileNotFoundError naming it if it is missing."""
    path = ASSETS_DIR.joinpath(*parts)
    if not path.exists():
        raise FileNotFoundError(f"vtg_gym asset not found: {path} (is the package installed with its data files?)")
    return path
