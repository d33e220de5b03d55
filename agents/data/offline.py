"""An offline dataset ready for training: episodes with their windows, frames at the network's input
size, and the seeded 7:1:2 split by episode.

Several dataset directories (e.g. the expert's data and DAgger rounds) open as one: each is split on
its own with the same seed, so adding a dataset never moves an episode of another between splits.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from agents.data.frames import cached_model_frames
from agents.data.semantic import cached_semantic, semantic_grid
from agents.data.splits import EVAL_SPLITS, SPLITS, split_episodes
from agents.data.windows import EpisodeWindows, episode_windows


#: The per-step fields training reads (the images go through the frame cache).
_FIELDS = ("position", "yaw", "speed", "command", "noise", "expert_action", "expert_plan", "lane_offset",
           "heading_error")


@dataclass
class EpisodeData:
    """One episode's arrays as training needs them. ``frames`` is None when not loaded."""

    index: int
    attrs: dict[str, Any]
    speed: np.ndarray          # [T] float32, m/s
    command: np.ndarray        # [T] int64
    noise: np.ndarray          # [T] bool
    expert_action: np.ndarray  # [T,3] float32: steer, throttle, brake
    windows: EpisodeWindows
    frames: torch.Tensor | None = field(default=None, repr=False)  # [T,3,H,W] uint8
    plan: np.ndarray | None = field(default=None, repr=False)  # [T,22,3] float32: the expert's plan (label)
    lane_offset: np.ndarray | None = field(default=None, repr=False)    # [T] float32, m (left positive)
    heading_error: np.ndarray | None = field(default=None, repr=False)  # [T] float32, rad
    pooled: torch.Tensor | None = field(default=None, repr=False)  # [T,P] float16: a frozen trunk's features
    semantic: torch.Tensor | None = field(default=None, repr=False)  # [T,h,w] uint8: pooled semantic labels

    @property
    def weather(self) -> str:
        return str(self.attrs.get("weather", "unknown"))

    @property
    def dt(self) -> float:
        return float(self.attrs.get("dt", 1.0 / 15.0))

    @property
    def time_s(self) -> np.ndarray:
        """[T] the time of every step from the episode's start [s]."""
        return np.arange(len(self.command)) * self.dt

    def __len__(self) -> int:
        return len(self.command)


class OfflineData:
    """Episodes of one or more ``vtg_gym.dataset`` directories, each split 7:1:2 (or ``ratios``) by
    episode with ``seed``.

    ``frame_size`` (H, W) is the network input; frames are loaded (and resized) only for the episodes
    of ``frame_splits``, so an evaluation does not hold the training images. ``semantic``: also load
    those episodes' semantic labels pooled onto the frame size's stride-8 grid (``ep.semantic``;
    agents.data.semantic); an episode recorded without them is an error naming it.
    """

    def __init__(self, path: str | os.PathLike | Sequence[str | os.PathLike], frame_size: tuple[int, int] | None,
                 ratios: Sequence[float] = (0.7, 0.1, 0.2), seed: int = 0,
                 frame_splits: Iterable[str] = SPLITS, semantic: bool = False):
        from vtg_gym.dataset import load  # the dataset format belongs to vtg_gym

        paths = [path] if isinstance(path, (str, os.PathLike)) else list(path)
        if not paths:
            raise ValueError("no dataset given")
        self.paths = [os.fspath(p) for p in paths]
        self.path = ", ".join(self.paths)
        datasets = [load(p) for p in self.paths]
        for p, ds in zip(self.paths, datasets):
            if len(ds) == 0:
                raise ValueError(f"dataset {p} has no episodes")
        #: (dataset, index within it) of every episode, in order
        self._where = [(ds, i) for ds in datasets for i in range(len(ds))]
        self.frame_size = frame_size
        self.ratios = tuple(float(r) for r in ratios)
        self.seed = seed
        frame_splits = set(frame_splits)
        unknown = frame_splits - set(SPLITS)
        if unknown:
            raise ValueError(f"unknown splits {sorted(unknown)}; valid: {SPLITS}")
        self.episodes: list[EpisodeData] = []
        # Frames are converted (or read from the frame cache) while reading; those of splits not asked
        # for are dropped once the split (which needs every episode's weather) is known.
        convert = frame_size is not None and bool(frame_splits)
        self.splits = {s: [] for s in SPLITS}
        for ds in datasets:
            base = len(self.episodes)
            raw_weather: list[str] = []
            for i in range(len(ds)):
                ep, attrs = ds.read(i, _FIELDS)
                raw_weather.append(str(attrs.get("weather", "unknown")))
                self.episodes.append(EpisodeData(
                    index=base + i, attrs=attrs,
                    speed=np.asarray(ep["speed"], np.float32),
                    command=np.asarray(ep["command"], np.int64),
                    noise=np.asarray(ep["noise"], bool),
                    expert_action=np.asarray(ep["expert_action"], np.float32),
                    windows=episode_windows(ep["position"], ep["yaw"], ep["speed"], ep["noise"]),
                    frames=self._frames(ds, i) if convert else None,
                    plan=np.asarray(ep["expert_plan"], np.float32) if "expert_plan" in ep else None,
                    lane_offset=np.asarray(ep["lane_offset"], np.float32),
                    heading_error=np.asarray(ep["heading_error"], np.float32),
                ))
            for name, idx in split_episodes(raw_weather, self.ratios, seed).items():
                self.splits[name] += [base + i for i in idx]
        self.split_of = {i: s for s, idx in self.splits.items() for i in idx}
        for ep in self.episodes:
            if self.split_of[ep.index] not in frame_splits:
                ep.frames = None
            elif semantic and convert:
                ep.semantic = self.load_semantic(ep.index)

    def load_semantic(self, index: int) -> torch.Tensor:
        """Semantic labels of episode ``index`` pooled onto the frame size's stride-8 grid, uint8 [T,h,w]
        (loaded once, then kept); ValueError if it was recorded without them."""
        ep = self.episodes[index]
        if ep.semantic is None:
            if self.frame_size is None:
                raise ValueError("this OfflineData was opened without a frame size")
            ep.semantic = self.read_semantic(index, semantic_grid(*self.frame_size))
        return ep.semantic

    def read_semantic(self, index: int, grid: tuple[int, int]) -> torch.Tensor:
        """Semantic labels of episode ``index`` pooled onto any ``grid`` (h, w), uint8 [T,h,w], through
        the episode's cache (not kept); ValueError if it was recorded without them."""
        ds, i = self._where[index]
        path = ds.path(i)

        def read():
            ep, _ = ds.read(i, ["semantic"])
            if "semantic" not in ep:
                raise ValueError(f"episode {path} has no semantic labels: record the data with "
                                 "python -m vtg_gym.collect --semantic")
            return ep["semantic"]

        return cached_semantic(path, read, grid)

    def episode_file(self, index: int):
        """The dataset file episode ``index`` was read from."""
        ds, i = self._where[index]
        return ds.path(i)

    def _frames(self, ds: Any, i: int) -> torch.Tensor:
        return cached_model_frames(ds.path(i), lambda: ds.read(i, ["image"])[0]["image"], *self.frame_size)

    def load_frames(self, index: int) -> torch.Tensor:
        """Frames of episode ``index`` at the network input size (loaded once, then kept)."""
        ep = self.episodes[index]
        if ep.frames is None:
            if self.frame_size is None:
                raise ValueError("this OfflineData was opened without a frame size")
            ds, i = self._where[index]
            ep.frames = self._frames(ds, i)
        return ep.frames

    def raw_images(self, index: int) -> np.ndarray:
        """The episode's camera images at their recorded size, uint8 [T,H,W,3] (read from disk)."""
        ds, i = self._where[index]
        return np.asarray(ds.read(i, ["image"])[0]["image"])

    def split(self, name: str) -> list[EpisodeData]:
        """The episodes of split ``name`` (train, val, test), or every episode for ``"all"`` (a held-out
        dataset that no model trained on)."""
        if name in self.splits:
            return [self.episodes[i] for i in self.splits[name]]
        if name == "all":
            return list(self.episodes)
        raise ValueError(f"unknown split {name!r}; valid: {EVAL_SPLITS}")

    def keep_every(self, name: str, every: int) -> None:
        """Thin split ``name`` (train, val, test or all) to every ``every``-th of its episodes, in order;
        later ``split(name)`` calls return the thinned list."""
        if every < 1:
            raise ValueError(f"keep every N-th episode needs N >= 1, got {every}")
        self.splits[name] = [ep.index for ep in self.split(name)][::every]

    def weathers(self) -> list[str]:
        return sorted({ep.weather for ep in self.episodes})
