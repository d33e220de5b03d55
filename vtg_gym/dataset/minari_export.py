"""Export an episode store (``vtg_gym.dataset``) to a Minari dataset that ``minari.load_dataset`` opens.

Why two formats: collection writes the per-episode store because it is atomic, resumable and shared by
parallel workers (see ``vtg_gym.dataset.store``); Minari is the Farama ecosystem's standard for offline
data, so a finished store is exported to it::

    python -m vtg_gym.dataset.minari_export data/vtg_driving --dataset-id vtg/driving-noise-v0

Mapping of one episode of T steps to a Minari episode:

* ``observations``: Dict(image uint8 HxWx3, speed float32[1], command Discrete(3), position
  float64[3], yaw float64[1]), T + 1 entries: the T recorded steps and the terminal observation
  (``final/*``; an older store without it repeats the last step's observation).
* ``actions``: the applied action (noise included), float32[3].
* ``rewards``; ``terminations`` true on the last step for success, collision and off_route;
  ``truncations`` true on the last step for timeout.
* ``infos`` (T + 1 entries, the first is the reset's): ``expert_action`` (the label), ``noise``,
  ``collision``, ``lane_offset``, ``heading_error``, ``route_completion``, ``time``.
* Each episode's condition (town, vehicle, weather, traffic, outcome, seed) goes into the dataset's
  ``description`` (JSON, key ``episodes``, in Minari's episode order); the full attributes stay in the
  store. Minari episode ``i`` is episode id ``store_episode_ids[i]`` of the store.

Images are stored raw (``jpeg_encoding=False``): lossless, and no jax is needed.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import warnings
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces

from vtg_gym.dataset.store import Dataset, DatasetError, Episode, load

INFO_FIELDS = ("expert_action", "noise", "collision", "lane_offset", "heading_error", "route_completion", "time")


def observation_space(height: int, width: int) -> spaces.Dict:
    return spaces.Dict({
        "image": spaces.Box(0, 255, (height, width, 3), np.uint8),
        "speed": spaces.Box(-20.0, 80.0, (1,), np.float32),
        "command": spaces.Discrete(3),
        "position": spaces.Box(-1e4, 1e4, (3,), np.float64),
        "yaw": spaces.Box(-np.pi, np.pi, (1,), np.float64),
    })


ACTION_SPACE = spaces.Box(np.array([-1, 0, 0], np.float32), np.array([1, 1, 1], np.float32), (3,), np.float32)


def episode_buffer(ep: Episode, index: int):
    """A ``minari.data_collector.EpisodeBuffer`` of one stored episode."""
    from minari.data_collector import EpisodeBuffer

    final = ep.final
    def obs_field(name: str, dtype) -> np.ndarray:
        last = final[name] if name in final else ep[name][-1]
        return np.concatenate([np.asarray(ep[name]), np.asarray(last)[None]]).astype(dtype)

    n = len(ep)
    obs = {
        "image": obs_field("image", np.uint8),
        "speed": obs_field("speed", np.float32).reshape(n + 1, 1),
        "command": obs_field("command", np.int64),
        "position": obs_field("position", np.float64),
        "yaw": obs_field("yaw", np.float64).reshape(n + 1, 1),
    }
    outcome = ep.attrs.get("outcome")
    term = np.zeros(n, bool)
    trunc = np.zeros(n, bool)
    if outcome == "timeout":
        trunc[-1] = True
    else:
        term[-1] = True
    infos = {}
    for name in INFO_FIELDS:
        arr = np.asarray(ep[name])
        infos[name] = np.concatenate([np.zeros_like(arr[:1]), arr])  # reset info first, as Minari expects
    return EpisodeBuffer(id=index, seed=ep.attrs.get("seed"), observations=obs,
                         actions=np.asarray(ep["action"], np.float32), rewards=list(np.asarray(ep["reward"], float)),
                         terminations=list(term), truncations=list(trunc), infos=infos)


@contextmanager
def _datasets_dir(path: str | os.PathLike | None):
    if path is None:
        yield
        return
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(Path(path).resolve())
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


def check_dataset_id(dataset_id: str, datasets_dir: str | os.PathLike | None = None, overwrite: bool = False) -> None:
    """Raise ValueError (ImportError without minari) now if ``export_to_minari`` would refuse
    ``dataset_id`` later: an id that already exists, unless ``overwrite``."""
    try:
        import minari
    except ImportError as e:
        raise ImportError("Minari export needs the 'minari' extra: pip install 'vtg_gym[minari]'") from e
    with _datasets_dir(datasets_dir):
        if dataset_id in minari.list_local_datasets() and not overwrite:
            raise ValueError(f"Minari dataset {dataset_id!r} already exists; pass --minari-overwrite (collect) or "
                             "--overwrite (minari_export) to replace it, or choose another id")


def export_to_minari(data: str | os.PathLike | Dataset, dataset_id: str, datasets_dir: str | os.PathLike | None = None,
                     chunk_episodes: int = 8, overwrite: bool = False, author: str | None = None):
    """Write the store at ``data`` as Minari dataset ``dataset_id``; return the ``MinariDataset``.

    ``datasets_dir`` overrides ``$MINARI_DATASETS_PATH`` (default ``~/.minari/datasets``). Episodes are
    added ``chunk_episodes`` at a time so memory stays bounded. An existing dataset id is an error
    unless ``overwrite``.
    """
    try:
        import minari
    except ImportError as e:
        raise ImportError("Minari export needs the 'minari' extra: pip install 'vtg_gym[minari]'") from e
    ds = data if isinstance(data, Dataset) else load(data)
    if len(ds) == 0:
        raise ValueError(f"{ds.root} holds no episodes to export")
    first = ds[0]
    h, w = first["image"].shape[1:3]
    with _datasets_dir(datasets_dir):
        if dataset_id in minari.list_local_datasets():
            if not overwrite:
                raise ValueError(f"Minari dataset {dataset_id!r} already exists; pass overwrite=True (--overwrite)")
            minari.delete_dataset(dataset_id)
        from vtg_gym.dataset.store import read_attrs

        keys = ("town", "vehicle", "weather", "traffic", "outcome", "seed")
        description = json.dumps({
            "source": "vtg_gym.collect episode store", "store": str(Path(ds.root).resolve()),
            "store_meta": ds.meta, "store_episode_ids": ds.episode_ids, "info_fields": list(INFO_FIELDS),
            "episodes": [{k: read_attrs(ds.root, i).get(k) for k in keys} for i in ds.episode_ids],
        })
        result = None
        for start in range(0, len(ds), chunk_episodes):
            buffers = []
            for i in range(start, min(start + chunk_episodes, len(ds))):
                ep = first if i == 0 else ds[i]
                if ep["image"].shape[1:3] != (h, w):
                    raise ValueError(f"episode {ds.episode_ids[i]} has images {ep['image'].shape[1:3]}, "
                                     f"the first has {(h, w)}: one Minari dataset needs one resolution")
                buffers.append(episode_buffer(ep, i))
            if result is None:
                with warnings.catch_warnings():  # no env spec, eval env or e-mail: documented above
                    warnings.filterwarnings("ignore", message=".*(author_email|eval_env|env_spec).*")
                    result = minari.create_dataset_from_buffers(
                        dataset_id, buffers, env=None, observation_space=observation_space(h, w),
                        action_space=ACTION_SPACE, algorithm_name="vtg_gym expert + AddNoise",
                        author=author or "vtg_gym", code_permalink="vtg_gym.dataset.minari_export",
                        description=description, jpeg_encoding=False)
            else:
                result.update_dataset_from_buffer(buffers)
        return minari.load_dataset(dataset_id)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m vtg_gym.dataset.minari_export",
                                description="Export a vtg_gym episode store to a Minari dataset.",
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("data", metavar="DATA", help="episode store directory (written by python -m vtg_gym.collect)")
    p.add_argument("--dataset-id", required=True, metavar="ID",
                   help="Minari dataset id, e.g. vtg/driving-noise-v0 ((namespace/)name-vN)")
    p.add_argument("--datasets-dir", default=None, metavar="DIR",
                   help="Minari datasets directory; None: $MINARI_DATASETS_PATH or ~/.minari/datasets")
    p.add_argument("--chunk-episodes", type=int, default=8, metavar="N", help="episodes held in memory at once")
    p.add_argument("--overwrite", action="store_true", help="replace an existing dataset with this id")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        ds = export_to_minari(args.data, args.dataset_id, args.datasets_dir, args.chunk_episodes, args.overwrite)
    except (ValueError, ImportError, DatasetError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"Minari dataset {args.dataset_id!r}: {ds.total_episodes} episodes, {ds.total_steps} steps")
    return 0


if __name__ == "__main__":
    sys.exit(main())
