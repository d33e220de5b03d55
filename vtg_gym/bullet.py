"""PyBullet, imported without the banner its C module prints.

``import pybullet`` writes "pybullet build time: <date>" to the process's standard error, once per
process: a collection or a benchmark with two workers prints it three times, between its progress
bars. Every module of the suite imports PyBullet from here::

    from vtg_gym.bullet import pybullet as p

The first import runs with file descriptor 2 pointed at the null device, and back after it (the
banner, and whatever else the process writes there during that tenth of a second: PyBullet's
warnings and errors later on reach stderr as before). Where stderr has no
file descriptor to point elsewhere, PyBullet is imported as it is, banner and all.
"""

from __future__ import annotations

import os
import sys


def _import_quietly():
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, AttributeError, ValueError):
        import pybullet

        return pybullet
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)
    return pybullet


pybullet = _import_quietly()

__all__ = ["pybullet"]
