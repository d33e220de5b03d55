"""The on-disk episode store: one compressed ``.npz`` per episode, written atomically.

Layout of a dataset directory::

    DIR/dataset.json            format version and how the data was made (e.g. the collector's options)
    DIR/episodes/ep_000000.npz  the per-step arrays of episode 0 and its attributes

An episode file is written to a temporary name in the same directory, flushed to disk and then
renamed into place, so a reader (or a resumed collector) sees either the whole episode or nothing.
This is why collection writes here and not straight into a Minari dataset: Minari's HDF5 backend keeps
every episode in one file, which a killed worker can leave half-written, and parallel workers cannot
share it. ``vtg_gym.dataset.minari_export`` turns a store into a Minari dataset.
"""

from __future__ import annotations

import json
import os
import re
import zipfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from vtg_gym.atomic import atomic_open, atomic_write_bytes
from vtg_gym.dataset.schema import FINAL_FIELDS, OPTIONAL_STEP_FIELDS, STEP_FIELDS, field_spec, validate_steps

FORMAT = "vtg_gym.episodes"
FORMAT_VERSION = 1
META_FILE = "dataset.json"
EPISODE_DIR = "episodes"
_EPISODE_RE = re.compile(r"^ep_(\d{6,})\.npz$")
_ATTRS_KEY = "__attrs__"
_FINAL_PREFIX = "final/"
_TMP_RE = re.compile(r"^\.ep_\d{6,}\.npz\.\d+\.tmp$")


class DatasetError(RuntimeError):
    """A dataset or episode file is missing, corrupted or not in vtg_gym's format."""


def episode_path(root: str | os.PathLike, episode_id: int) -> Path:
    return Path(root) / EPISODE_DIR / f"ep_{episode_id:06d}.npz"


def create(root: str | os.PathLike, meta: dict[str, Any] | None = None) -> Path:
    """Create (or reuse) a dataset directory and write its ``dataset.json``. Returns the path."""
    root = Path(root)
    (root / EPISODE_DIR).mkdir(parents=True, exist_ok=True)
    doc = {"format": FORMAT, "version": FORMAT_VERSION, "meta": meta or {}}
    atomic_write_bytes(root / META_FILE, json.dumps(doc, indent=2, sort_keys=True).encode())
    return root


def write_episode(root: str | os.PathLike, episode_id: int, steps: dict[str, np.ndarray], attrs: dict[str, Any],
                  final: dict[str, np.ndarray] | None = None) -> Path:
    """Write one episode atomically. ``steps`` must hold every field of ``STEP_FIELDS`` (and may hold
    those of ``OPTIONAL_STEP_FIELDS``); ``final``
    (optional) the terminal observation's fields of ``FINAL_FIELDS`` (without a time axis)."""
    validate_steps(steps)
    names = list(STEP_FIELDS) + [n for n in OPTIONAL_STEP_FIELDS if n in steps]
    arrays = {name: np.asarray(steps[name], dtype=field_spec(name).dtype) for name in names}
    for name, value in (final or {}).items():
        if name not in FINAL_FIELDS:
            raise ValueError(f"final observation field {name!r} is not one of {list(FINAL_FIELDS)}")
        arr = np.asarray(value, dtype=field_spec(name).dtype)
        if arr.shape != arrays[name].shape[1:]:
            raise ValueError(f"final {name!r} has shape {arr.shape}, steps have {arrays[name].shape[1:]}")
        arrays[_FINAL_PREFIX + name] = arr
    attrs = dict(attrs, episode_id=int(episode_id))
    arrays[_ATTRS_KEY] = np.array(json.dumps(attrs, sort_keys=True))
    path = episode_path(root, episode_id)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path, "wb") as f:
        np.savez_compressed(f, **arrays)
    return path


class Episode:
    """One recorded episode. ``ep["image"]`` or ``ep.image`` is a per-step array; ``ep.attrs`` a dict."""

    def __init__(self, path: Path):
        self.path = path
        try:
            with np.load(path, allow_pickle=False) as z:
                self._arrays = {name: z[name] for name in z.files}
        except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError) as e:
            raise DatasetError(f"corrupted episode file {path}: {e}") from e
        if _ATTRS_KEY not in self._arrays:
            raise DatasetError(f"{path} is not a vtg_gym episode: it has no attributes record")
        self.attrs: dict[str, Any] = json.loads(str(self._arrays.pop(_ATTRS_KEY)))
        #: The terminal observation (fields of FINAL_FIELDS), empty when the writer did not store it.
        self.final: dict[str, np.ndarray] = {k[len(_FINAL_PREFIX):]: self._arrays.pop(k)
                                             for k in list(self._arrays) if k.startswith(_FINAL_PREFIX)}
        try:
            self._length = validate_steps(self._arrays)
        except ValueError as e:
            raise DatasetError(f"malformed episode file {path}: {e}") from e

    def __len__(self) -> int:
        return self._length

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._arrays:
            raise KeyError(f"unknown episode field {name!r}; fields are {sorted(self._arrays)}")
        return self._arrays[name]

    def __getattr__(self, name: str) -> np.ndarray:
        arrays = self.__dict__.get("_arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(name)

    def keys(self) -> list[str]:
        return sorted(self._arrays)

    def __repr__(self) -> str:
        a = self.attrs
        return (f"Episode(id={a.get('episode_id')}, steps={len(self)}, town={a.get('town')}, "
                f"vehicle={a.get('vehicle')}, weather={a.get('weather')}, outcome={a.get('outcome')})")


class Dataset:
    """A directory of episodes. ``len(ds)`` episodes; ``ds[i]`` loads the i-th (sorted by id)."""

    def __init__(self, root: str | os.PathLike):
        self.root = Path(root)
        meta_path = self.root / META_FILE
        if not self.root.is_dir():
            why = "it is a file, not a dataset directory" if self.root.exists() else "the directory does not exist"
            raise DatasetError(f"no dataset at {self.root}: {why}")
        if not meta_path.is_file():
            raise DatasetError(f"{self.root} is not a vtg_gym dataset: {meta_path} is missing")
        try:
            doc = json.loads(meta_path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise DatasetError(f"corrupted dataset metadata {meta_path}: {e}") from e
        if doc.get("format") != FORMAT:
            raise DatasetError(f"{meta_path} is not a {FORMAT} file (format={doc.get('format')!r})")
        if doc.get("version", 0) > FORMAT_VERSION:
            raise DatasetError(f"{meta_path} has format version {doc['version']}; this vtg_gym reads <= {FORMAT_VERSION}")
        self.meta: dict[str, Any] = doc.get("meta", {})
        self.episode_ids: list[int] = episode_ids(self.root)
        self._paths = [episode_path(self.root, i) for i in self.episode_ids]

    def __len__(self) -> int:
        return len(self._paths)

    def __getitem__(self, index: int) -> Episode:
        if not -len(self) <= index < len(self):
            raise IndexError(f"episode index {index} out of range for a dataset of {len(self)} episodes")
        return Episode(self._paths[index])

    def __iter__(self) -> Iterator[Episode]:
        for i in range(len(self)):
            yield self[i]

    def path(self, index: int) -> Path:
        """The file of the ``index``-th episode."""
        return self._paths[index]

    def read(self, index: int, names: Iterable[str]) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Only the per-step arrays ``names`` (those the episode has) and the attributes of the
        ``index``-th episode: a reader that does not need the images does not decompress them."""
        path = self._paths[index]
        try:
            with np.load(path, allow_pickle=False) as z:
                attrs = json.loads(str(z[_ATTRS_KEY]))
                arrays = {n: z[n] for n in names if n in z.files}
        except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError) as e:
            raise DatasetError(f"corrupted episode file {path}: {e}") from e
        lengths = {n: len(a) for n, a in arrays.items()}
        if len(set(lengths.values())) > 1:
            raise DatasetError(f"malformed episode file {path}: fields have different lengths {lengths}")
        return arrays, attrs

    def __repr__(self) -> str:
        return f"Dataset({str(self.root)!r}, episodes={len(self)})"


def episode_ids(root: str | os.PathLike) -> list[int]:
    """The ids of the complete episodes in a dataset directory (temporary files are ignored)."""
    ep_dir = Path(root) / EPISODE_DIR
    if not ep_dir.is_dir():
        return []
    ids = [int(m.group(1)) for m in (_EPISODE_RE.match(p.name) for p in ep_dir.iterdir()) if m]
    return sorted(ids)


def read_attrs(root: str | os.PathLike, episode_id: int) -> dict[str, Any]:
    """An episode's attributes without loading its arrays (fast: for summaries and resuming)."""
    path = episode_path(root, episode_id)
    try:
        with np.load(path, allow_pickle=False) as z:
            return json.loads(str(z[_ATTRS_KEY]))
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError) as e:
        raise DatasetError(f"corrupted episode file {path}: {e}") from e


def remove_stale_temporaries(root: str | os.PathLike) -> int:
    """Delete the temporary files that writers killed mid-write left behind; return how many.
    Only call this while no writer is active in ``root``."""
    ep_dir = Path(root) / EPISODE_DIR
    if not ep_dir.is_dir():
        return 0
    stale = [p for p in ep_dir.iterdir() if _TMP_RE.match(p.name)]
    for p in stale:
        p.unlink(missing_ok=True)
    return len(stale)


def read_meta(root: str | os.PathLike) -> dict[str, Any] | None:
    """The ``meta`` of a dataset directory's ``dataset.json``, or None if it has none."""
    path = Path(root) / META_FILE
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text()).get("meta", {})
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise DatasetError(f"corrupted dataset metadata {path}: {e}") from e


def load(path: str | os.PathLike) -> Dataset:
    """Open a dataset written by ``python -m vtg_gym.collect`` (or ``write_episode``)."""
    return Dataset(path)
