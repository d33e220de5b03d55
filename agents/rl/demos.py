"""Expert demonstrations of ``agents.rl.train_imitation`` on disk, for ``--resume``.

Array observations (``state``) keep imitation's own format (``imitation.data.serialize``). imitation
1.0.1 refuses to serialize ``DictObs`` (the ``camera`` observation), so those trajectories are written
one ``.npz`` each: ``obs.<key>`` arrays, ``acts``, ``terminal`` and the infos as JSON (arrays become
lists). A save is written into a temporary folder and renamed into place, so an interrupted save
leaves no half set of demonstrations for a resume to read.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any, Sequence

import numpy as np


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def save(path: Path, trajectories: Sequence[Any]) -> None:
    """Write ``trajectories`` (imitation ``Trajectory``/``TrajectoryWithRew``) to the folder ``path``."""
    from imitation.data import serialize, types

    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    if not any(isinstance(t.obs, types.DictObs) for t in trajectories):
        serialize.save(tmp, trajectories)
    else:
        tmp.mkdir(parents=True)
        for i, t in enumerate(trajectories):
            arrays = {f"obs.{k}": np.asarray(v) for k, v in t.obs.items()}
            infos = json.dumps([_plain(i) for i in t.infos]) if t.infos is not None else ""
            np.savez(tmp / f"traj_{i:06d}.npz", acts=t.acts, terminal=np.array(t.terminal),
                     infos=np.array(infos), **arrays)
    shutil.rmtree(path, ignore_errors=True)
    tmp.rename(path)


def load(path: Path) -> list[Any]:
    """The trajectories :func:`save` wrote to ``path``."""
    from imitation.data import serialize, types

    files = sorted(Path(path).glob("traj_*.npz"))
    if not files:
        return list(serialize.load(path))
    out = []
    for f in files:
        with np.load(f) as z:
            obs = types.DictObs({k[len("obs."):]: z[k] for k in z.files if k.startswith("obs.")})
            text = str(z["infos"])
            infos = np.array(json.loads(text), dtype=object) if text else None
            out.append(types.Trajectory(obs=obs, acts=z["acts"], infos=infos, terminal=bool(z["terminal"])))
    return out
