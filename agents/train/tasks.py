"""How a kind of model is trained: which steps are samples, how batches are planned and built, the
normalisation statistics, the loss. ``TRAINING_TASKS`` maps a ``ModelSpec.task`` to its class and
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
from agents.frame_planner.model import frame_planner_loss
from agents.data.batching import (
    build_control_batch,
    build_frame_batch,
    build_trajectory_batch,
    control_samples,
    make_clips,
    pack_batches,
)
from agents.data.frames import as_tensor, cache_file, load_cached
from agents.data.semantic import class_weights
from agents.data.offline import EpisodeData, OfflineData
from agents.data.stats import format_counts, image_channel_stats, moment_stats, sample_counts
from agents.data.splits import SPLITS
from agents.data.windows import recent_noise
from agents.nn.normalizer import IMAGENET_MEAN, IMAGENET_STD
from agents.train.checkpoint import state_digest
from agents.train.config import TrainConfig
from agents.trajectory.losses import trajectory_loss
from agents.trajectory.spec import CONTROL_HZ, PAST_OFFSETS
from agents.trajectory.stops import stop_samples
from vtg_gym.routing.route_parts import turn_steps

Mask = Callable[[EpisodeData], np.ndarray]


def uses_plan(cfg: TrainConfig, ep: EpisodeData) -> bool:
    """Whether ``ep``'s trajectory labels are the expert's plans (else the future driven)."""
    return cfg.labels == "plan" and ep.plan is not None


def trajectory_targets(cfg: TrainConfig, ep: EpisodeData) -> np.ndarray:
    """[T,22,3] trajectory labels of ``ep``: its plans, or the futures of its windows."""
    return ep.plan if uses_plan(cfg, ep) else ep.windows.future


def _trajectory_samples(cfg: TrainConfig) -> Mask:
    """With plan labels every step; with future labels the windows fully inside the episode whose
    future t .. t+44 has no active perturbation."""
    return lambda ep: np.ones(len(ep), bool) if uses_plan(cfg, ep) else ep.windows.valid


def _plan_samples(cfg: TrainConfig) -> Mask:
    """Every step of episodes that recorded the expert's plan (the frame planner's labels)."""
    return lambda ep: np.full(len(ep), ep.plan is not None)


def _noise_free_samples(cfg: TrainConfig) -> Mask:
    """Steps with no perturbation now or in the last ``recovery_margin_s`` (CILRS)."""
    return lambda ep: ~recent_noise(ep.noise, int(round(cfg.recovery_margin_s / ep.dt)))


def _all_samples(cfg: TrainConfig) -> Mask:
    """Every step, recovery and perturbed ones included, with the expert's un-noised label (CILRS++)."""
    return lambda ep: np.ones(len(ep), bool)


SAMPLE_SELECTIONS: dict[str, Callable[[TrainConfig], Mask]] = {
    "trajectory": _trajectory_samples,
    "plan": _plan_samples,
    "noise_free": _noise_free_samples,
    "all": _all_samples,
}


def _epoch_rng(seed: int, epoch: int) -> np.random.Generator:
    return np.random.default_rng([seed, epoch, 0x5eed])


def _set_image_stats(model: nn.Module, data: OfflineData, cfg: TrainConfig) -> None:
    if cfg.init_encoder:
        return  # the pretrained encoder came with its own normalisation (agents.train.init)
    if cfg.image_stats == "imagenet":
        model.image_norm.set(IMAGENET_MEAN, IMAGENET_STD)
    else:
        model.image_norm.set(*image_channel_stats(data.split("train")))


def straight_history(motions: torch.Tensor, rows: torch.Tensor) -> torch.Tensor:
    """``motions`` [B,12,3] with the rows ``rows`` [B] bool replaced by straight driving at the current
    speed: x = 0, y = v * (k - 11) * stride * dt, v = v (the copy keeps the other rows)."""
    if not bool(rows.any()):
        return motions
    out = motions.clone()
    v = motions[rows, -1, 2:3]                                               # [R,1]
    t = torch.tensor(PAST_OFFSETS, dtype=motions.dtype, device=motions.device) / CONTROL_HZ  # [12], <= 0
    out[rows, :, 0] = 0.0
    out[rows, :, 1] = v * t
    out[rows, :, 2] = v
    return out


class TrajectoryTask:
    """Windowed trajectory models (VTGNet, ablations, baselines): clip batches, one command each."""

    def __init__(self, cfg: TrainConfig, samples: str):
        self.cfg = cfg
        self.mask = SAMPLE_SELECTIONS[samples](cfg)

    def stops(self, ep: EpisodeData) -> np.ndarray:
        """[T] bool: samples of ``ep`` where the vehicle moves and the label stops."""
        return self.mask(ep) & stop_samples(ep.windows.motions[:, -1, 2], trajectory_targets(self.cfg, ep)[:, -1, 2])

    def turns(self, ep: EpisodeData) -> np.ndarray:
        """[T] bool: samples of ``ep`` in a turn or the seconds after one (``vtg_gym.routing.route_parts``)."""
        return turn_mask(self.mask)(ep)

    def describe(self, data: OfflineData) -> str:
        counts = sample_counts(data, self.mask)
        future_eps = [ep for ep in data.episodes if not uses_plan(self.cfg, ep)]
        masked = {s: int(sum((ep.windows.in_range & ep.windows.noise_overlap).sum() for ep in data.split(s)
                             if not uses_plan(self.cfg, ep))) for s in SPLITS}
        title = ("trajectory samples (labels: the expert's plan at every step):" if not future_eps else
                 "trajectory samples (labels: the future driven, window clean of noise):"
                 if len(future_eps) == len(data.episodes) else
                 f"trajectory samples (labels: plans; the future driven in {len(future_eps)} episodes without plans):")
        extra = [("masked: noise in future", masked)] if future_eps else []
        if self.cfg.stop_oversample > 1:
            extra.append((f"stops (drawn {self.cfg.stop_oversample}x)",
                          {s: int(sum(self.stops(ep).sum() for ep in data.split(s))) for s in SPLITS}))
        return format_counts(counts, title, extra + turn_counts(self.cfg, data, self.mask))

    def fit_normalizers(self, model: nn.Module, data: OfflineData) -> None:
        _set_image_stats(model, data, self.cfg)
        rows = [ep.windows.motions[self.mask(ep)] for ep in data.split("train")]
        model.motion_norm.set(*moment_stats(np.concatenate(rows)))
        if self.cfg.output_stats:
            future = np.concatenate([trajectory_targets(self.cfg, ep)[self.mask(ep)] for ep in data.split("train")])
            model.output_scale.set(*moment_stats(future.reshape(len(future), -1)))

    def prepare(self, model: nn.Module, data: OfflineData, log: Callable[[str], None] = print) -> None:
        """With a frozen trunk: cache every loaded frame's pooled trunk features (``ep.pooled``)."""
        if not self.cfg.freeze_trunk:
            return
        trunks = [b.encoder.trunk for b in model.branches]
        for t in trunks:
            t.requires_grad_(False)
        ref = trunks[0].state_dict()
        if any(any(not torch.equal(v, t.state_dict()[k]) for k, v in ref.items()) for t in trunks[1:]):
            raise ValueError("--freeze-trunk needs the same trunk in every branch (start them with --init-encoder)")
        enc = model.branches[0].encoder
        was = enc.training
        enc.eval()
        frames = 0
        h, w = data.frame_size
        key = state_digest("trunk", {"size": [h, w], "fast_cpu": enc.fast_cpu,
                                     "norm": model.image_norm.mean.tolist() + model.image_norm.std.tolist()},
                           enc.trunk.state_dict())[:16]

        def features(ep: EpisodeData) -> np.ndarray:
            with torch.no_grad():
                return torch.cat([enc.pooled(model.image_norm(ep.frames[i:i + 256]))
                                  for i in range(0, len(ep.frames), 256)]).to(torch.float16).numpy()

        for ep in data.episodes:
            if ep.frames is not None:
                path = cache_file(data.episode_file(ep.index), f"pooled_{key}")
                ep.pooled = as_tensor(load_cached(path, lambda: features(ep), mmap=True))
                ep.frames = None  # the trunk is fixed: the pixels are not needed any more
                frames += len(ep.pooled)
        enc.train(was)
        log(f"frozen trunk: pooled features of {frames} frames (cached in the datasets' .cache/pooled_{key})")

    def train_mode(self, model: nn.Module) -> None:
        """model.train(), with a frozen trunk kept in eval mode, and with --frozen-trunk-bn the trunks'
        batch norms."""
        model.train()
        if self.cfg.freeze_trunk:
            for b in model.branches:
                b.encoder.trunk.eval()
        elif self.cfg.frozen_trunk_bn:
            for b in model.branches:
                for m in b.encoder.trunk.modules():
                    if isinstance(m, nn.modules.batchnorm._BatchNorm):
                        m.eval()

    def plan(self, data: OfflineData, split: str, epoch: int | None) -> list[Any]:
        """Training (``epoch`` given): shuffled clips of ``clip_len``, the stop samples' clips repeated
        ``stop_oversample`` times in all and the turn samples' ``turn_oversample`` times (a stop in a turn
        is drawn for both); evaluation: fixed long clips, each sample once."""
        eps = data.split(split)
        if epoch is None:
            clips = make_clips(eps, self.mask, 32, self.cfg.sample_stride)
            return pack_batches(clips, 64)
        rng = _epoch_rng(self.cfg.seed, epoch)
        clips = make_clips(eps, self.mask, self.cfg.clip_len, self.cfg.sample_stride, rng)
        if self.cfg.stop_oversample > 1:
            clips += make_clips(eps, self.stops, self.cfg.clip_len, self.cfg.sample_stride, rng) * (self.cfg.stop_oversample - 1)
        if self.cfg.turn_oversample > 1:
            clips += make_clips(eps, self.turns, self.cfg.clip_len, self.cfg.sample_stride, rng) * (self.cfg.turn_oversample - 1)
        return pack_batches(clips, self.cfg.batch_size, rng, min_size=2)

    def batch(self, data: OfflineData, item: Any):
        return build_trajectory_batch(data.episodes, item, lambda ep: trajectory_targets(self.cfg, ep))

    def forward(self, model: nn.Module, batch):
        motions = batch.motions
        if model.training and self.cfg.history_dropout > 0:
            rows = torch.rand(len(batch)) < self.cfg.history_dropout  # drawn on the CPU: the same on every device
            motions = straight_history(motions, rows.to(motions.device))
        if batch.pooled:
            return model.forward_pooled(batch.frames, batch.frame_index, motions, batch.command)
        if self.cfg.shared_frames:
            return model.forward_shared(batch.frames, batch.frame_index, motions, batch.command)
        return model(batch.window_images(), motions, batch.command)

    def loss(self, model: nn.Module, batch) -> torch.Tensor:
        out = self.forward(model, batch)
        return trajectory_loss(out.trajectory, out.log_var, batch.target, self.cfg.beta_nll)


def turn_mask(mask: Callable[[EpisodeData], np.ndarray]) -> Callable[[EpisodeData], np.ndarray]:
    """The samples of ``mask`` in a turn or the seconds after one (``vtg_gym.routing.route_parts``)."""
    return lambda ep: mask(ep) & turn_steps(ep.time_s, ep.command)


def turn_counts(cfg: TrainConfig, data: OfflineData, mask: Callable[[EpisodeData], np.ndarray]) -> list:
    """The training log's line of turn samples per split, with ``turn_oversample`` (none without it)."""
    if cfg.turn_oversample == 1:
        return []
    turns = turn_mask(mask)
    return [(f"turns+exits (drawn {cfg.turn_oversample}x)",
             {s: int(sum(turns(ep).sum() for ep in data.split(s))) for s in SPLITS})]


def single_frame_plan(cfg: TrainConfig, eps: list[EpisodeData], mask: Callable[[EpisodeData], np.ndarray],
                      epoch: int | None) -> list[Any]:
    """Batches of (episode, step) pairs of single-frame models. Training (``epoch`` given): shuffled, the
    turn samples ``turn_oversample`` times in all; evaluation: in order, each sample once."""
    pairs = control_samples(eps, mask)
    if epoch is None:
        return [pairs[i:i + 128] for i in range(0, len(pairs), 128)]
    if cfg.turn_oversample > 1:
        pairs = np.concatenate([pairs] + [control_samples(eps, turn_mask(mask))] * (cfg.turn_oversample - 1))
    rng = _epoch_rng(cfg.seed, epoch)
    pairs = pairs[rng.permutation(len(pairs))]
    bs = cfg.batch_size
    return [pairs[i:i + bs] for i in range(0, len(pairs), bs) if len(pairs[i:i + bs]) >= 2]


class FrameTask:
    """Single-frame plan models (the frame planner): random samples, mixed commands, plan labels."""

    def __init__(self, cfg: TrainConfig, samples: str):
        self.cfg = cfg
        self.mask = SAMPLE_SELECTIONS[samples](cfg)

    def describe(self, data: OfflineData) -> str:
        return format_counts(sample_counts(data, self.mask), "frame samples (labels: the expert's plan):",
                             turn_counts(self.cfg, data, self.mask))

    def fit_normalizers(self, model: nn.Module, data: OfflineData) -> None:
        _set_image_stats(model, data, self.cfg)
        train = data.split("train")
        if not any(ep.plan is not None for ep in train):
            raise ValueError("the frame planner trains on the expert's plans, and no training episode has them "
                             "(`expert_plan`: record the data with this version of python -m vtg_gym.collect)")
        model.speed_norm.set(*moment_stats(np.concatenate([ep.speed[self.mask(ep)] for ep in train])[:, None]))
        plans = np.concatenate([ep.plan[self.mask(ep)] for ep in train if ep.plan is not None])
        model.output_scale.set(*moment_stats(plans.reshape(len(plans), -1)))
        lane = np.concatenate([np.stack([ep.lane_offset, ep.heading_error], 1)[self.mask(ep)] for ep in train])
        model.lane_scale.set(*moment_stats(lane))
        if model.semantic_head is not None:  # rare classes (walkers) weigh more in the semantic loss
            model.semantic_class_weight.copy_(class_weights([ep.semantic[self.mask(ep)] for ep in train]))

    def plan(self, data: OfflineData, split: str, epoch: int | None) -> list[Any]:
        return single_frame_plan(self.cfg, data.split(split), self.mask, epoch)

    def batch(self, data: OfflineData, item: Any):
        return build_frame_batch(data.episodes, item)

    def forward(self, model: nn.Module, batch):
        return model(batch.images, batch.speed, batch.command)

    def loss(self, model: nn.Module, batch) -> torch.Tensor:
        return frame_planner_loss(self.forward(model, batch), model, batch.plan, batch.lane, batch.semantic)


class ControlTask:
    """Single-frame control models (CILRS, CILRS++): random samples, mixed commands."""

    def __init__(self, cfg: TrainConfig, samples: str):
        self.cfg = cfg
        self.mask = SAMPLE_SELECTIONS[samples](cfg)

    def describe(self, data: OfflineData) -> str:
        return format_counts(sample_counts(data, self.mask), "control samples:", turn_counts(self.cfg, data, self.mask))

    def fit_normalizers(self, model: nn.Module, data: OfflineData) -> None:
        _set_image_stats(model, data, self.cfg)
        speeds = np.concatenate([ep.speed[self.mask(ep)] for ep in data.split("train")])
        model.speed_norm.set(*moment_stats(speeds[:, None]))

    def plan(self, data: OfflineData, split: str, epoch: int | None) -> list[Any]:
        return single_frame_plan(self.cfg, data.split(split), self.mask, epoch)

    def batch(self, data: OfflineData, item: Any):
        return build_control_batch(data.episodes, item)

    def forward(self, model: nn.Module, batch):
        return model(batch.images, batch.speed, batch.command)

    def loss(self, model: nn.Module, batch) -> torch.Tensor:
        out = self.forward(model, batch)
        target_speed = model.speed_norm(batch.speed.view(-1, 1)).squeeze(1)
        return cilrs_loss(out, batch.action, target_speed, model.config)


TRAINING_TASKS: dict[str, type] = {"trajectory": TrajectoryTask, "control": ControlTask, "frame": FrameTask}
