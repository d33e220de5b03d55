"""Expert demonstrations of ``agents.rl.train_imitation`` on disk, for ``--resume``.

They are written in imitation's own format (``imitation.data.serialize``: every observation the BC
policy learns from is an array, the camera's flattened by ``vtg_gym.wrappers.flat_camera``), into a
temporary folder that is renamed into place, so an interrupted save leaves no half set of
demonstrations for a resume to read. imitation reads them back as float64 (its HuggingFace round trip),
twice the memory of the float32 camera vector; :func:`load` casts them to the observation space's
dtype (exact: they were float32 when saved).
"""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path
from typing import Any, Sequence

import numpy as np


def save(path: Path, trajectories: Sequence[Any]) -> None:
    """Write ``trajectories`` (imitation ``Trajectory``/``TrajectoryWithRew``) to the folder ``path``."""
    from imitation.data import serialize

    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    serialize.save(tmp, trajectories)
    shutil.rmtree(path, ignore_errors=True)
    tmp.rename(path)


def load(path: Path, dtype: np.dtype | None = None) -> list[Any]:
    """The trajectories :func:`save` (or imitation's DAgger) wrote to ``path``, their observations in
    ``dtype`` when given (the venv's ``observation_space.dtype``)."""
    from imitation.data import serialize

    trajs = list(serialize.load(path))
    if dtype is None:
        return trajs
    return [dataclasses.replace(t, obs=np.asarray(t.obs).astype(dtype, copy=False)) for t in trajs]
