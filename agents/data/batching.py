"""Batches built from contiguous clips, so overlapping windows share frames.

A *clip* is a run of samples of one episode and one command whose steps are ``sample_stride`` apart.
With stride 2, consecutive samples t, t+2, ... reuse 11 of each other's 12 frames: a clip of L samples
needs L + 11 distinct frames instead of 12 L. A *batch* packs clips of one command (each command
branch trains on its own data, as in the authors' script) up to ``batch_size`` samples.

``TrajectoryBatch`` holds each distinct frame once (``frames``) and, per window, indices into it
(``frame_index``); ``window_images()`` expands it to the per-window layout [B,12,3,H,W].

Every random choice comes from the ``rng`` passed in; a plan (the list of batches of an epoch) is a
pure function of the data, the options and the rng seed, so a resumed run can skip what it has done.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import torch

from agents.data.offline import EpisodeData
from agents.data.windows import past_steps
from agents.trajectory.spec import COMMANDS


@dataclass(frozen=True)
class Clip:
    """Samples ``steps`` (sorted) of episode ``episode`` (index in ``OfflineData.episodes``), one command."""

    episode: int
    command: int
    steps: np.ndarray

    def __len__(self) -> int:
        return len(self.steps)


def make_clips(episodes: Sequence[EpisodeData], mask: Callable[[EpisodeData], np.ndarray], clip_len: int,
               sample_stride: int, rng: np.random.Generator | None = None) -> list[Clip]:
    """Cut every episode's samples (``mask(ep)`` [T] bool) into clips of at most ``clip_len`` samples.

    Samples are grouped by command and by step modulo ``sample_stride``; a clip never bridges a gap.
    A run of R samples becomes ceil(R / clip_len) clips of near-equal length (the fewest clips, so the
    fewest frames); with ``rng`` the longer clips are placed at random, so boundaries move per epoch.
    """
    if clip_len < 1 or sample_stride < 1:
        raise ValueError(f"clip_len and sample_stride must be >= 1, got {clip_len}, {sample_stride}")
    clips: list[Clip] = []
    for ep in episodes:
        keep = np.asarray(mask(ep), dtype=bool)
        for c in range(len(COMMANDS)):
            steps = np.flatnonzero(keep & (ep.command == c))
            for phase in range(sample_stride):
                run = steps[steps % sample_stride == phase]
                if run.size == 0:
                    continue
                for piece in np.split(run, np.flatnonzero(np.diff(run) != sample_stride) + 1):
                    n = -(-len(piece) // clip_len)
                    sizes = np.full(n, len(piece) // n)
                    sizes[: len(piece) - sizes.sum()] += 1
                    if rng is not None:
                        sizes = rng.permutation(sizes)
                    clips += [Clip(ep.index, c, part) for part in np.split(piece, np.cumsum(sizes)[:-1])]
    return clips


def pack_batches(clips: Sequence[Clip], batch_size: int, rng: np.random.Generator | None = None,
                 min_size: int = 1) -> list[list[Clip]]:
    """Pack whole clips of the same command into batches of at most ``batch_size`` samples (a clip
    longer than ``batch_size`` is cut); batches under ``min_size`` are dropped. With ``rng`` the clip
    order and the order of batches are shuffled."""
    if batch_size < 1:
        raise ValueError(f"batch_size must be >= 1, got {batch_size}")
    batches: list[list[Clip]] = []
    for c in range(len(COMMANDS)):
        mine = [clip for clip in clips if clip.command == c]
        if rng is not None:
            mine = [mine[i] for i in rng.permutation(len(mine))]
        current: list[Clip] = []
        size = 0
        for clip in mine:
            for start in range(0, len(clip), batch_size):
                part = Clip(clip.episode, c, clip.steps[start:start + batch_size])
                if size + len(part) > batch_size:
                    batches.append(current)
                    current, size = [], 0
                current.append(part)
                size += len(part)
        if current:
            batches.append(current)
    batches = [b for b in batches if sum(len(c) for c in b) >= min_size]
    if rng is not None:
        batches = [batches[i] for i in rng.permutation(len(batches))]
    return batches


@dataclass
class TrajectoryBatch:
    """Windows sharing a pool of distinct frames (or, with a frozen trunk, of their pooled features)."""

    frames: torch.Tensor       # [F,3,H,W] uint8, each distinct frame once; [F,P] features when ``pooled``
    frame_index: torch.Tensor  # [B,12] long: frames of window b
    motions: torch.Tensor      # [B,12,3] float32
    command: torch.Tensor      # [B] long
    target: torch.Tensor       # [B,22,3] float32
    episode: np.ndarray        # [B] episode index
    step: np.ndarray           # [B] step t
    pooled: bool = False       # ``frames`` holds cached pooled trunk features, not pixels

    def __len__(self) -> int:
        return int(self.command.shape[0])

    def window_images(self) -> torch.Tensor:
        """The per-window layout [B,12,3,H,W] (each window's frames copied out)."""
        return self.frames[self.frame_index]


def build_trajectory_batch(episodes: Sequence[EpisodeData], clips: Sequence[Clip],
                           targets_of: Callable[[EpisodeData], np.ndarray] | None = None) -> TrajectoryBatch:
    """Gather the frames (or cached pooled features), motions and labels of ``clips`` (``episodes``
    indexed by ``Clip.episode``). ``targets_of(ep)`` [T,22,3] gives the labels (default: the futures)."""
    pools, indices, motions, targets, cmds, eps, steps = [], [], [], [], [], [], []
    base = 0
    pooled = bool(clips) and episodes[clips[0].episode].pooled is not None
    for clip in clips:
        ep = episodes[clip.episode]
        source = ep.pooled if pooled else ep.frames
        if source is None:
            raise ValueError(f"episode {clip.episode} has no frames loaded")
        needed = past_steps(clip.steps)
        distinct, inverse = np.unique(needed, return_inverse=True)
        pools.append(source[torch.from_numpy(distinct)])
        indices.append(inverse.reshape(needed.shape) + base)
        base += distinct.size
        motions.append(ep.windows.motions[clip.steps])
        targets.append((ep.windows.future if targets_of is None else targets_of(ep))[clip.steps])
        cmds.append(ep.command[clip.steps])
        eps.append(np.full(clip.steps.size, clip.episode))
        steps.append(clip.steps)
    return TrajectoryBatch(
        frames=torch.cat(pools),
        frame_index=torch.from_numpy(np.concatenate(indices)).long(),
        motions=torch.from_numpy(np.concatenate(motions)),
        command=torch.from_numpy(np.concatenate(cmds)).long(),
        target=torch.from_numpy(np.concatenate(targets)),
        episode=np.concatenate(eps),
        step=np.concatenate(steps),
        pooled=pooled,
    )


@dataclass
class ControlBatch:
    """Single-frame samples for end-to-end control (CILRS)."""

    images: torch.Tensor   # [B,3,H,W] uint8
    speed: torch.Tensor    # [B] float32 m/s
    command: torch.Tensor  # [B] long
    action: torch.Tensor   # [B,3] float32: the expert's un-noised steer, throttle, brake
    episode: np.ndarray
    step: np.ndarray

    def __len__(self) -> int:
        return int(self.command.shape[0])


@dataclass
class FrameBatch:
    """Single-frame samples with the expert's plan and the lane pose (the frame planner)."""

    images: torch.Tensor   # [B,3,H,W] uint8
    speed: torch.Tensor    # [B] float32 m/s
    command: torch.Tensor  # [B] long
    plan: torch.Tensor     # [B,22,3] float32
    lane: torch.Tensor     # [B,2] float32: lane offset [m], heading error [rad]
    semantic: torch.Tensor | None = None  # [B,H/8,W/8] uint8 class ids, when every episode has them loaded

    def __len__(self) -> int:
        return int(self.command.shape[0])


def build_frame_batch(episodes: Sequence[EpisodeData], pairs: np.ndarray) -> FrameBatch:
    """Gather images, speeds, commands, plans and lane poses (and semantic labels, where loaded) of
    (episode, step) ``pairs`` [B,2]."""
    images, speed, cmd, plan, lane, semantic = [], [], [], [], [], []
    for e, t in pairs:
        ep = episodes[int(e)]
        if ep.frames is None or ep.plan is None:
            raise ValueError(f"episode {int(e)} has no frames or no plans loaded")
        images.append(ep.frames[int(t)])
        speed.append(ep.speed[t])
        cmd.append(ep.command[t])
        plan.append(ep.plan[t])
        lane.append((ep.lane_offset[t], ep.heading_error[t]))
        if ep.semantic is not None:
            semantic.append(ep.semantic[int(t)])
    if semantic and len(semantic) != len(images):
        raise ValueError("some episodes of this batch have semantic labels and some do not: train on data "
                         "recorded with --semantic only")
    return FrameBatch(torch.stack(images), torch.tensor(np.asarray(speed, np.float32)),
                      torch.tensor(np.asarray(cmd)).long(), torch.from_numpy(np.asarray(plan, np.float32)),
                      torch.tensor(np.asarray(lane, np.float32)), torch.stack(semantic) if semantic else None)


def control_samples(episodes: Sequence[EpisodeData], mask: Callable[[EpisodeData], np.ndarray]) -> np.ndarray:
    """All (episode index, step) pairs [N,2] where ``mask(ep)`` is True."""
    rows = [np.stack([np.full(s.size, ep.index), s], axis=1)
            for ep in episodes for s in [np.flatnonzero(mask(ep))] if s.size]
    return np.concatenate(rows) if rows else np.zeros((0, 2), np.int64)


def build_control_batch(episodes: Sequence[EpisodeData], pairs: np.ndarray) -> ControlBatch:
    """Gather images, speeds, commands and expert actions of (episode, step) ``pairs`` [B,2]."""
    images, speed, cmd, act = [], [], [], []
    for e, t in pairs:
        ep = episodes[int(e)]
        if ep.frames is None:
            raise ValueError(f"episode {int(e)} has no frames loaded")
        images.append(ep.frames[int(t)])
        speed.append(ep.speed[t])
        cmd.append(ep.command[t])
        act.append(ep.expert_action[t])
    return ControlBatch(torch.stack(images), torch.tensor(np.asarray(speed, np.float32)),
                        torch.tensor(np.asarray(cmd)).long(), torch.from_numpy(np.asarray(act, np.float32)),
                        pairs[:, 0].copy(), pairs[:, 1].copy())
