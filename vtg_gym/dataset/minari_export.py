"""Export an episode store (``vtg_gym.dataset``) to a Minari dataset that ``minari.load_dataset`` opens.

Why two formats: collection writes the per-episode store because it is atomic, resumable and shared by
parallel workers (see ``vtg_gym.dataset.store``); Minari is the Farama ecosystem's standard for offline
data, so a finished store is exported to it::

    python -m vtg_gym.dataset.minari_export data/vtg_driving --dataset-id vtg/driving-noise-v0

Mapping of one episode of T steps to a Minari episode:

* ``observations``: the env's own observation Dict (image uint8 HxWx3, speed float32[1], command
  Discrete(3), odometry float32[3]: x forward, y left [m], yaw [rad] from the start pose), T + 1
  entries: the T recorded steps and the terminal observation (``final/*``; an older store without it
  repeats the last step's observation). A store recorded before the collector kept ``odometry``
  gets it from the first recorded pose (the start pose, within a few cm).
* ``actions``: the applied action (noise included), float32[3]. **The imitation label is
  ``infos["expert_action"]``**: :func:`vtg_gym.dataset.minari_labels.expert_transitions` returns
  imitation ``Transitions`` with either, chosen explicitly.
* ``rewards``; ``terminations`` true on the last step for success, collision and off_route;
  ``truncations`` true on the last step for timeout.
* ``infos`` (T + 1 entries): ``expert_action`` (the label), ``noise``, ``collision``, ``lane_offset``,
  ``heading_error``, ``route_completion``, ``time``, the first entry the reset's (zeros) and entry
  t + 1 step t's; and the world pose of each observation, ``position`` [T+1,3] (x, y, z [m]) and
  ``yaw`` [T+1] (rad), aligned with ``observations``; for a collection recorded with ``--semantic``,
  ``semantic`` [T+1,H,W] (uint8, ``vtg_gym.render.labels.SEMANTIC_CLASSES``), the per-pixel classes
  of each observation's image (the terminal one repeats the last recorded).
* ``env_spec``: ``vtg_gym/Drive-v0`` with the collection's town, vehicle, traffic, weathers, camera
  size and route lengths, behind AddNoise with the collection's period; ``eval_env_spec``: the
  benchmark task of that town, vehicle and traffic (all weathers, AddNoise every 5 s). So
  ``recover_environment()`` and ``recover_environment(eval_env=True)`` build envs whose spaces are the
  dataset's. One env spec holds one (town, vehicle, traffic): a store that mixes several is refused
  unless ``where`` picks one (``--where town=Town01 vehicle=car traffic=dynamic``).
* ``description`` (JSON): ``card`` (a short dataset card: episodes, frames, km, hours, conditions,
  noise, collector version), the store's name and metadata (no machine paths), and each episode's
  condition (town, vehicle, weather, traffic, outcome, seed) under ``episodes``, in Minari's order;
  Minari episode ``i`` is episode id ``store_episode_ids[i]`` of the store.

Images are stored raw (``jpeg_encoding=False``): lossless, and no jax is needed.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import socket
import sys
import warnings
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces

from vtg_gym.dataset.store import Dataset, DatasetError, Episode, load
from vtg_gym.geometry import to_odometry_frame, wrap_angle
from vtg_gym.outcome import Outcome
from vtg_gym.strict import positive_int

INFO_FIELDS = ("expert_action", "noise", "collision", "lane_offset", "heading_error", "route_completion", "time")


def observation_space(height: int, width: int) -> spaces.Dict:
    """The env's camera observation space (``vtg_gym/Drive-v0``, ``observation="camera"``)."""
    from vtg_gym.envs.drive_env import camera_observation_space

    return camera_observation_space(height, width)


def odometry_from_poses(position: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """[N,3] x forward, y left [m], yaw [rad] of each pose in the frame of the first one."""
    xy = to_odometry_frame(position[:, :2], position[0, :2], yaw[0])
    return np.concatenate([xy, wrap_angle(yaw - yaw[0])[:, None]], axis=1).astype(np.float32)


def action_space() -> spaces.Box:
    """The env's action space (steer, throttle, brake)."""
    from vtg_gym.envs.drive_env import ACTION_HIGH, ACTION_LOW

    return spaces.Box(ACTION_LOW, ACTION_HIGH, (3,), np.float32)


def episode_buffer(ep: Episode, index: int):
    """A ``minari.data_collector.EpisodeBuffer`` of one stored episode."""
    from minari.data_collector import EpisodeBuffer

    from vtg_gym.envs.drive_env import SPEED_HIGH_M_S, SPEED_LOW_M_S

    final = ep.final
    def obs_field(name: str, dtype) -> np.ndarray:
        last = final[name] if name in final else ep[name][-1]
        return np.concatenate([np.asarray(ep[name]), np.asarray(last)[None]]).astype(dtype)

    n = len(ep)
    position, yaw = obs_field("position", np.float64), obs_field("yaw", np.float64)
    recorded = "odometry" in ep.keys()
    odometry = obs_field("odometry", np.float32) if recorded else odometry_from_poses(position, yaw)
    limit = np.array([5000, 5000, np.pi], np.float32)
    obs = {
        "image": obs_field("image", np.uint8),
        "speed": np.clip(obs_field("speed", np.float32).reshape(n + 1, 1), SPEED_LOW_M_S, SPEED_HIGH_M_S),
        "command": obs_field("command", np.int64),
        "odometry": np.clip(odometry, -limit, limit),
    }
    outcome = ep.attrs.get("outcome")
    term = np.zeros(n, bool)
    trunc = np.zeros(n, bool)
    if outcome == Outcome.TIMEOUT:
        trunc[-1] = True
    else:
        term[-1] = True
    infos = {}
    for name in INFO_FIELDS:
        arr = np.asarray(ep[name])
        infos[name] = np.concatenate([np.zeros_like(arr[:1]), arr])  # reset info first, as Minari expects
    if "semantic" in ep.keys():  # recorded with --semantic: the labels of each observed image
        arr = np.asarray(ep["semantic"])
        infos["semantic"] = np.concatenate([arr, arr[-1:]])  # entry t: observation t's (the last repeated)
    infos["position"], infos["yaw"] = position, yaw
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


def check_id_form(dataset_id: str) -> None:
    """Raise ValueError unless ``dataset_id`` has Minari's form ``(namespace/)name-vN``, version included
    (minari itself fails on a missing version with a TypeError, after writing the dataset's folder)."""
    from minari.dataset.minari_dataset import DATASET_ID_RE

    match = DATASET_ID_RE.fullmatch(dataset_id)
    if match is None or match.group("version") is None:
        raise ValueError(f"Minari dataset id {dataset_id!r} is not of the form (namespace/)name-vN, "
                         "e.g. vtg/driving-v0 (letters, digits, '-' and '_'; the version is required)")


def check_dataset_id(dataset_id: str, datasets_dir: str | os.PathLike | None = None, overwrite: bool = False) -> None:
    """Raise ValueError (ImportError without minari) now if ``export_to_minari`` would refuse
    ``dataset_id`` later: an id not of Minari's form, or one that already exists, unless ``overwrite``."""
    try:
        import minari  # noqa: F401  (the extra is installed)
    except ImportError as e:
        raise ImportError("Minari export needs the 'minari' extra: pip install 'vtg_gym[minari]'") from e
    check_id_form(dataset_id)
    with _datasets_dir(datasets_dir):
        if not overwrite:
            _refuse_existing(dataset_id, "pass --minari-overwrite (collect) or --overwrite (minari_export) to "
                                         "replace it, or choose another id")


def _refuse_existing(dataset_id: str, hint: str) -> None:
    """ValueError if a folder for ``dataset_id`` exists in the current Minari datasets directory (a whole
    dataset, or a half-written one that minari does not list, left by an export of an earlier version)."""
    import minari
    from minari.storage.datasets_root_dir import get_dataset_path

    path = get_dataset_path(dataset_id)
    if path.exists():
        what = ("already exists" if dataset_id in minari.list_local_datasets()
                else f"has a folder that is no whole dataset ({path}, an interrupted export)")
        raise ValueError(f"Minari dataset {dataset_id!r} {what}; {hint}")


def _staging_dir() -> Path:
    """A hidden datasets directory inside the current one (``.partial-HOST-PID``: minari lists no hidden
    folder, and a rename within one file system is atomic), for this process's export to be written in
    whole before it is moved into place; those left by killed exports of this host are removed."""
    from minari.storage.datasets_root_dir import get_dataset_path

    root, host = get_dataset_path(), socket.gethostname()
    for old in root.glob(f".partial-{host}-*"):  # also a killed overwrite's ".replaced" old dataset
        pid = old.name.rsplit("-", 1)[-1].removesuffix(".replaced")
        if pid.isdigit() and not _alive(int(pid)):
            shutil.rmtree(old, ignore_errors=True)
    staging = root / f".partial-{host}-{os.getpid()}"
    shutil.rmtree(staging, ignore_errors=True)
    return staging


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


CONDITION_KEYS = ("town", "vehicle", "traffic")


def _drive_spec(kwargs: dict[str, Any], noise_period_s: float | None):
    """``vtg_gym/Drive-v0``'s ``EnvSpec`` with ``kwargs``, behind AddNoise every ``noise_period_s`` (None: none)."""
    import dataclasses

    import gymnasium as gym
    from gymnasium.envs.registration import WrapperSpec

    import vtg_gym  # noqa: F401  (registers the ids)

    wrappers = () if noise_period_s is None else (
        WrapperSpec("AddNoise", "vtg_gym.wrappers.add_noise:AddNoise", {"period_s": float(noise_period_s)}),)
    return dataclasses.replace(gym.spec("vtg_gym/Drive-v0"), kwargs=kwargs, additional_wrappers=wrappers)


def env_spec(condition: dict[str, Any], meta: dict[str, Any], weathers: list[str], size: tuple[int, int]):
    """The ``EnvSpec`` that reproduces a store's collection conditions (see the module docstring)."""
    from vtg_gym.weather.presets import WEATHERS

    collect = meta.get("collect", {})
    kwargs: dict[str, Any] = {k: condition[k] for k in CONDITION_KEYS}
    kwargs["weather"] = "all" if sorted(weathers) == sorted(WEATHERS) else (weathers[0] if len(weathers) == 1
                                                                            else list(weathers))
    kwargs["camera"] = {"height": int(size[0]), "width": int(size[1])}
    if collect.get("route_length_m"):
        kwargs["route_length_m"] = list(collect["route_length_m"])
    period = float(collect.get("noise_period_s") or 6.0) if collect.get("noise", True) else None
    return _drive_spec(kwargs, period)


def eval_env_spec(condition: dict[str, Any], size: tuple[int, int]):
    """The ``EnvSpec`` of the benchmark task with this (town, vehicle, traffic): all weathers, AddNoise 5 s."""
    from vtg_gym.benchmark.tasks import TASKS

    key = tuple(condition[k] for k in CONDITION_KEYS)
    if not any((t.town, t.vehicle, t.traffic) == key for t in TASKS.values()):
        return None
    kwargs = dict(condition, weather="all", camera={"height": int(size[0]), "width": int(size[1])})
    return _drive_spec(kwargs, 5.0)


def parse_where(items: list[str] | None) -> dict[str, str]:
    """``["town=Town01", ...]`` -> ``{"town": "Town01", ...}`` (keys: town, vehicle, traffic, weather)."""
    out: dict[str, str] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or key not in CONDITION_KEYS + ("weather",):
            raise ValueError(f"--where {item!r}: expected KEY=VALUE with KEY one of town, vehicle, traffic, weather")
        out[key] = value
    return out


def dataset_card(name: str, attrs: list[dict[str, Any]], frames: int, meta: dict[str, Any]) -> str:
    """A short dataset card (markdown)."""
    import vtg_gym

    km = sum(float(a.get("distance_m") or 0.0) for a in attrs) / 1000
    hours = sum(float(a.get("duration_s") or 0.0) for a in attrs) / 3600
    conds = sorted({"/".join(str(a.get(k)) for k in CONDITION_KEYS) for a in attrs})
    weathers = sorted({str(a.get("weather")) for a in attrs})
    collect = meta.get("collect", {})
    noise = (f"AddNoise every {collect.get('noise_period_s')} s (labels: the expert's un-noised actions)"
             if collect.get("noise", True) else "no noise")
    outcomes = {o: sum(a.get("outcome") == o for a in attrs) for o in sorted({str(a.get("outcome")) for a in attrs})}
    return (f"# {name}\n\nvtg_gym {vtg_gym.__version__} episode store exported to Minari.\n\n"
            f"- episodes: {len(attrs)}; frames: {frames}; {km:.1f} km; {hours:.2f} h\n"
            f"- conditions (town/vehicle/traffic): {', '.join(conds)}; weathers: {', '.join(weathers)}\n"
            f"- noise: {noise}\n- outcomes: {outcomes}\n"
            f"- driver: {collect.get('agent', 'expert')}; labeller: {collect.get('labeller', 'expert')}\n"
            f"- actions are the applied (noisy) ones; train on infos['expert_action'] "
            f"(vtg_gym.dataset.minari_labels.expert_transitions)\n")


def export_to_minari(data: str | os.PathLike | Dataset, dataset_id: str, datasets_dir: str | os.PathLike | None = None,
                     chunk_episodes: int = 8, overwrite: bool = False, author: str | None = None,
                     where: dict[str, str] | None = None):
    """Write the store at ``data`` as Minari dataset ``dataset_id``; return the ``MinariDataset``.

    ``datasets_dir`` overrides ``$MINARI_DATASETS_PATH`` (default ``~/.minari/datasets``). Episodes are
    added ``chunk_episodes`` at a time so memory stays bounded. An existing dataset id is an error
    unless ``overwrite``. ``where`` keeps only the episodes whose attributes match (town, vehicle,
    traffic, weather); the episodes left must share one (town, vehicle, traffic).
    """
    try:
        import minari
    except ImportError as e:
        raise ImportError("Minari export needs the 'minari' extra: pip install 'vtg_gym[minari]'") from e
    from vtg_gym.dataset.store import read_attrs

    check_id_form(dataset_id)

    ds = data if isinstance(data, Dataset) else load(data)
    if len(ds) == 0:
        raise ValueError(f"{ds.root} holds no episodes to export")
    where = dict(where or {})
    all_attrs = [read_attrs(ds.root, i) for i in ds.episode_ids]
    chosen = [k for k, a in enumerate(all_attrs) if all(str(a.get(key)) == v for key, v in where.items())]
    if not chosen:
        raise ValueError(f"no episode of {Path(ds.root).name} matches --where {where}")
    attrs = [all_attrs[k] for k in chosen]
    conditions = sorted({tuple(str(a.get(k)) for k in CONDITION_KEYS) for a in attrs})
    if len(conditions) > 1:
        options = "; ".join(" ".join(f"{k}={v}" for k, v in zip(CONDITION_KEYS, c)) for c in conditions)
        raise ValueError(f"the store mixes {len(conditions)} (town, vehicle, traffic) conditions, and one Minari "
                         f"env spec holds one: export each with --where (where=...): {options}")
    condition = dict(zip(CONDITION_KEYS, conditions[0]))
    first = ds[chosen[0]]
    h, w = first["image"].shape[1:3]
    with _datasets_dir(datasets_dir):
        if not overwrite:
            _refuse_existing(dataset_id, "pass overwrite=True (--overwrite)")
        staging = _staging_dir()
    # Written in a staging directory, then moved into place: an export killed half-way leaves no dataset
    # under the id (and an existing one is replaced only by a whole new one).
    try:
        with _datasets_dir(staging):
            keys = ("town", "vehicle", "weather", "traffic", "outcome", "seed")
            frames = sum(int(a.get("steps") or 0) for a in attrs)
            name = Path(ds.root).name
            description = json.dumps({
                "card": dataset_card(dataset_id, attrs, frames, ds.meta),
                "source": "vtg_gym.collect episode store", "store": name, "where": where,
                "store_meta": ds.meta, "store_episode_ids": [ds.episode_ids[k] for k in chosen],
                "info_fields": list(INFO_FIELDS) + ["position", "yaw"],
                "episodes": [{k: a.get(k) for k in keys} for a in attrs],
            })
            spec = env_spec(condition, ds.meta, sorted({str(a.get("weather")) for a in attrs}), (h, w))
            eval_spec = eval_env_spec(condition, (h, w))
            result = None
            for start in range(0, len(chosen), chunk_episodes):
                buffers = []
                for j in range(start, min(start + chunk_episodes, len(chosen))):
                    ep = first if j == 0 else ds[chosen[j]]
                    if ep["image"].shape[1:3] != (h, w):
                        raise ValueError(f"episode {ds.episode_ids[chosen[j]]} has images {ep['image'].shape[1:3]}, "
                                         f"the first has {(h, w)}: one Minari dataset needs one resolution")
                    buffers.append(episode_buffer(ep, j))
                if result is None:
                    with warnings.catch_warnings():  # no e-mail: documented above
                        warnings.filterwarnings("ignore", message=".*author_email.*")
                        result = minari.create_dataset_from_buffers(
                            dataset_id, buffers, env=spec, eval_env=eval_spec,
                            observation_space=observation_space(h, w), action_space=action_space(),
                            algorithm_name="vtg_gym expert + AddNoise", author=author or "vtg_gym", code_permalink="vtg_gym.dataset.minari_export",
                            description=description, jpeg_encoding=False)
                else:
                    result.update_dataset_from_buffer(buffers)
    except BaseException:  # an error or Ctrl-C: nothing is left half-written
        shutil.rmtree(staging, ignore_errors=True)
        raise
    with _datasets_dir(datasets_dir):
        _publish(staging, dataset_id, overwrite)
        return minari.load_dataset(dataset_id)


def _publish(staging: Path, dataset_id: str, overwrite: bool) -> None:
    """Move the whole dataset ``dataset_id`` written in ``staging`` into the current datasets directory
    (and minari's metadata of each namespace it is in, where that has none), then remove ``staging``.
    An existing dataset is an error unless ``overwrite`` (one may have been written meanwhile); it is
    set aside until the new one is in place, and put back if the move fails."""
    from minari.storage.datasets_root_dir import get_dataset_path

    final = get_dataset_path(dataset_id)
    if not overwrite and final.exists():
        shutil.rmtree(staging, ignore_errors=True)
        _refuse_existing(dataset_id, "pass overwrite=True (--overwrite)")
    final.parent.mkdir(parents=True, exist_ok=True)
    old = staging.with_name(staging.name + ".replaced")
    if final.exists():
        os.replace(final, old)
    try:
        os.replace(staging / dataset_id, final)
    except BaseException:
        if old.exists():
            os.replace(old, final)
        raise
    shutil.rmtree(old, ignore_errors=True)
    namespace = Path(dataset_id).parent
    while namespace != Path("."):
        meta, there = staging / namespace / "namespace_metadata.json", get_dataset_path(str(namespace))
        if meta.is_file() and not (there / meta.name).exists():
            shutil.copy2(meta, there / meta.name)
        namespace = namespace.parent
    shutil.rmtree(staging, ignore_errors=True)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m vtg_gym.dataset.minari_export",
                                description="Export a vtg_gym episode store to a Minari dataset.",
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("data", metavar="DATA", help="episode store directory (written by python -m vtg_gym.collect)")
    p.add_argument("--dataset-id", required=True, metavar="ID",
                   help="Minari dataset id, e.g. vtg/driving-noise-v0 ((namespace/)name-vN)")
    p.add_argument("--datasets-dir", default=None, metavar="DIR",
                   help="Minari datasets directory; None: $MINARI_DATASETS_PATH or ~/.minari/datasets")
    p.add_argument("--chunk-episodes", type=positive_int, default=8, metavar="N",
                   help="episodes held in memory at once")
    p.add_argument("--overwrite", action="store_true", help="replace an existing dataset with this id")
    p.add_argument("--where", nargs="+", default=None, metavar="KEY=VALUE",
                   help="export only the episodes with these attributes (town, vehicle, traffic, weather); "
                        "needed when the store mixes several (town, vehicle, traffic)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        ds = export_to_minari(args.data, args.dataset_id, args.datasets_dir, args.chunk_episodes, args.overwrite,
                              where=parse_where(args.where))
    except (ValueError, ImportError, DatasetError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"Minari dataset {args.dataset_id!r}: {ds.total_episodes} episodes, {ds.total_steps} steps")
    return 0


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
