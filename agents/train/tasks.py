"""How a kind of model is trained: which steps are samples, how batches are planned and built, the
normalisation statistics, the loss. ``TASKS`` maps a ``ModelSpec.task`` to its class and
``SAMPLE_SELECTIONS`` a ``ModelSpec.samples`` to its mask, so the trainer has no per-model branches.

A *plan* is the list of batches of an epoch (clips or sample pairs, not tensors), a pure function of
the data, the options and (for training) ``(seed, epoch)``: a resumed run rebuilds it and skips the
batches it has done.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import torch
from torch import nn

from agents.cilrs.loss import cilrs_loss
from agents.data.batching import (
    build_control_batch,
    build_trajectory_batch,
    control_samples,
    make_clips,
    pack_batches,
)
from agents.data.offline import EpisodeData, OfflineData
from agents.data.stats import format_counts, image_channel_stats, moment_stats, sample_counts
from agents.data.splits import SPLITS
from agents.data.windows import recent_noise
from agents.nn.normalizer import IMAGENET_MEAN, IMAGENET_STD
from agents.train.config import TrainConfig
from agents.trajectory.losses import trajectory_loss

Mask = Callable[[EpisodeData], np.ndarray]


def _trajectory_samples(cfg: TrainConfig) -> Mask:
    """Windows fully inside the episode whose future t .. t+44 has no active perturbation."""
    return lambda ep: ep.windows.valid


def _noise_free_samples(cfg: TrainConfig) -> Mask:
    """Steps with no perturbation now or in the last ``recovery_margin_s`` (CILRS)."""
    return lambda ep: ~recent_noise(ep.noise, int(round(cfg.recovery_margin_s / ep.dt)))


def _all_samples(cfg: TrainConfig) -> Mask:
    """Every step, recovery and perturbed ones included, with the expert's un-noised label (CILRS++)."""
    return lambda ep: np.ones(len(ep), bool)


SAMPLE_SELECTIONS: dict[str, Callable[[TrainConfig], Mask]] = {
    "trajectory": _trajectory_samples,
    "noise_free": _noise_free_samples,
    "all": _all_samples,
}


def _epoch_rng(seed: int, epoch: int) -> np.random.Generator:
    return np.random.default_rng([seed, epoch, 0x5eed])


def _set_image_stats(model: nn.Module, data: OfflineData, cfg: TrainConfig) -> None:
    if cfg.image_stats == "imagenet":
        model.image_norm.set(IMAGENET_MEAN, IMAGENET_STD)
    else:
        model.image_norm.set(*image_channel_stats(data.split("train")))


class TrajectoryTask:
    """Windowed trajectory models (VTGNet, ablations, baselines): clip batches, one command each."""

    def __init__(self, cfg: TrainConfig, samples: str):
        self.cfg = cfg
        self.mask = SAMPLE_SELECTIONS[samples](cfg)

    def describe(self, data: OfflineData) -> str:
        counts = sample_counts(data, self.mask)
        masked = {s: int(sum((ep.windows.in_range & ep.windows.noise_overlap).sum() for ep in data.split(s)))
                  for s in SPLITS}
        return format_counts(counts, "trajectory samples (future window clean of noise):",
                             [("masked: noise in future", masked)])

    def fit_normalizers(self, model: nn.Module, data: OfflineData) -> None:
        _set_image_stats(model, data, self.cfg)
        rows = [ep.windows.motions[self.mask(ep)] for ep in data.split("train")]
        model.motion_norm.set(*moment_stats(np.concatenate(rows)))
        if self.cfg.output_stats:
            future = np.concatenate([ep.windows.future[self.mask(ep)] for ep in data.split("train")])
            model.output_scale.set(*moment_stats(future.reshape(len(future), -1)))

    def plan(self, data: OfflineData, split: str, epoch: int | None) -> list[Any]:
        """Training (``epoch`` given): shuffled clips of ``clip_len``; evaluation: fixed long clips."""
        eps = data.split(split)
        if epoch is None:
            clips = make_clips(eps, self.mask, 32, self.cfg.sample_stride)
            return pack_batches(clips, 64)
        rng = _epoch_rng(self.cfg.seed, epoch)
        clips = make_clips(eps, self.mask, self.cfg.clip_len, self.cfg.sample_stride, rng)
        return pack_batches(clips, self.cfg.batch_size, rng, min_size=2)

    def batch(self, data: OfflineData, item: Any):
        return build_trajectory_batch(data.episodes, item)

    def forward(self, model: nn.Module, batch):
        if self.cfg.shared_frames:
            return model.forward_shared(batch.frames, batch.frame_index, batch.motions, batch.command)
        return model(batch.window_images(), batch.motions, batch.command)

    def loss(self, model: nn.Module, batch) -> torch.Tensor:
        out = self.forward(model, batch)
        return trajectory_loss(out.trajectory, out.log_var, batch.target)


class ControlTask:
    """Single-frame control models (CILRS, CILRS++): random samples, mixed commands."""

    def __init__(self, cfg: TrainConfig, samples: str):
        self.cfg = cfg
        self.mask = SAMPLE_SELECTIONS[samples](cfg)

    def describe(self, data: OfflineData) -> str:
        return format_counts(sample_counts(data, self.mask), "control samples:")

    def fit_normalizers(self, model: nn.Module, data: OfflineData) -> None:
        _set_image_stats(model, data, self.cfg)
        speeds = np.concatenate([ep.speed[self.mask(ep)] for ep in data.split("train")])
        model.speed_norm.set(*moment_stats(speeds[:, None]))

    def plan(self, data: OfflineData, split: str, epoch: int | None) -> list[Any]:
        pairs = control_samples(data.split(split), self.mask)
        if epoch is None:
            return [pairs[i:i + 128] for i in range(0, len(pairs), 128)]
        rng = _epoch_rng(self.cfg.seed, epoch)
        pairs = pairs[rng.permutation(len(pairs))]
        bs = self.cfg.batch_size
        return [pairs[i:i + bs] for i in range(0, len(pairs), bs) if len(pairs[i:i + bs]) >= 2]

    def batch(self, data: OfflineData, item: Any):
        return build_control_batch(data.episodes, item)

    def forward(self, model: nn.Module, batch):
        return model(batch.images, batch.speed, batch.command)

    def loss(self, model: nn.Module, batch) -> torch.Tensor:
        out = self.forward(model, batch)
        target_speed = model.speed_norm(batch.speed.view(-1, 1)).squeeze(1)
        return cilrs_loss(out, batch.action, target_speed, model.config)


TASKS: dict[str, type] = {"trajectory": TrajectoryTask, "control": ControlTask}
