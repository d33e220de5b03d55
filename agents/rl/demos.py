"""Expert demonstrations of ``agents.rl.train_imitation`` on disk, for ``--resume``.

They are written in imitation's own format (``imitation.data.serialize``: every observation the BC
policy learns from is an array, the camera's flattened by ``vtg_gym.wrappers.flat_camera``), into a
temporary folder that is renamed into place, so an interrupted save leaves no half set of
demonstrations for a resume to read.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any, Sequence


def save(path: Path, trajectories: Sequence[Any]) -> None:
    """Write ``trajectories`` (imitation ``Trajectory``/``TrajectoryWithRew``) to the folder ``path``."""
    from imitation.data import serialize

    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    serialize.save(tmp, trajectories)
    shutil.rmtree(path, ignore_errors=True)
    tmp.rename(path)


def load(path: Path) -> list[Any]:
    """The trajectories :func:`save` wrote to ``path``."""
    from imitation.data import serialize

    return list(serialize.load(path))
