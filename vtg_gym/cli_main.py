"""How every command-line tool of the suite ends: its exit code, or one line for an OS error.

An ``OSError`` that no tool handles itself (disk full, permission denied, a missing or read-only
output folder, a file where a folder should be) would end in a traceback; ``run_main`` prints
``error: <what went wrong>: <path>`` instead and exits with code 1. Writers keep what they finished
(episodes, checkpoints and results are written to temporary files and renamed), so rerunning the same
command after fixing the cause carries on.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import NoReturn


def describe_os_error(e: OSError) -> str:
    """``"No space left on device: runs/x/last.pt"``: the reason and the path(s) it concerns."""
    reason = e.strerror or str(e) or type(e).__name__
    paths = [str(p) for p in (e.filename, e.filename2) if p is not None]
    return f"{reason}: {' -> '.join(paths)}" if paths else reason


def run_main(main: Callable[[], int | None]) -> NoReturn:
    """Run a tool's ``main()`` and exit with its return code (module docstring)."""
    try:
        code = main()
    except OSError as e:
        print(f"error: {describe_os_error(e)}", file=sys.stderr)
        raise SystemExit(1) from None
    raise SystemExit(code or 0)
