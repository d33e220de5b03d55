"""The command-branched trajectory model shared by VTGNet, its ablations and the offline baselines.

Three branches (turn left, turn right, keep straight), each with its own ``FrameEncoder`` (MobileNet-V2)
and its own generator. A sample runs through the branch its command selects; no other branch is
touched, so only that branch gets gradients.

Two ways in, the same numbers out:

* ``forward(images[B,12,3,H,W], motions[B,12,3], command[B])``: each window on its own.
* ``forward_shared(frames[F,3,H,W], frame_index[B,12], motions, command)``: windows index a pool of
  distinct frames; each frame's CNN features are computed once per batch (per branch that uses it),
  and batch norm counts it as often as windows use it, so values and gradients match ``forward``.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from torch import nn

from agents.nn.frame_encoder import FrameEncoder, FrameEncoderConfig
from agents.nn.normalizer import ImageStandardizer, Standardizer
from agents.trajectory.output import TrajectoryOutput
from agents.trajectory.spec import COMMANDS, FUTURE_POINTS, VALUES


class TrajectoryBranch(nn.Module):
    """One command's sub-network: a frame encoder and a generator."""

    def __init__(self, encoder: FrameEncoder, generator: nn.Module):
        super().__init__()
        self.encoder = encoder
        self.generator = generator


class BranchedTrajectoryModel(nn.Module):
    """``make_generator()`` builds one branch's generator: ``(features[B,12,D], motions[B,12,3]) ->
    TrajectoryOutput`` (motions already standardised)."""

    def __init__(self, encoder_cfg: FrameEncoderConfig, make_generator: Callable[[], nn.Module]):
        super().__init__()
        self.image_norm = ImageStandardizer()
        self.motion_norm = Standardizer(VALUES)
        self.output_scale = Standardizer(FUTURE_POINTS * VALUES)
        self.branches = nn.ModuleList(
            TrajectoryBranch(FrameEncoder(encoder_cfg), make_generator()) for _ in COMMANDS)

    def zero_init_outputs(self) -> None:
        """Zero the last Linear of every head of every branch (``--zero-init-heads``): the model starts
        by predicting the training mean trajectory (and, with uncertainty, log variance = the training
        variance), a smooth speed profile, instead of 66 independent random projections of the
        features that training has to cancel first."""
        with torch.no_grad():
            for branch in self.branches:
                for layer in branch.generator.output_layers():
                    layer.weight.zero_()
                    layer.bias.zero_()

    # -- the two training / evaluation entry points ------------------------------------------------
    def forward(self, images: torch.Tensor, motions: torch.Tensor, command: torch.Tensor) -> TrajectoryOutput:
        """images [B,12,3,H,W] (uint8 or float in [0,1]), motions [B,12,3], command [B] in {0,1,2}."""
        if images.dim() != 5:
            raise ValueError(f"images must be [B,12,3,H,W], got shape {tuple(images.shape)}")
        b, k = images.shape[:2]
        frames = images.reshape(b * k, *images.shape[2:])
        frame_index = torch.arange(b * k, device=images.device).view(b, k)
        return self._run(frames, frame_index, motions, command, "windows")

    def forward_shared(self, frames: torch.Tensor, frame_index: torch.Tensor, motions: torch.Tensor,
                       command: torch.Tensor) -> TrajectoryOutput:
        """frames [F,3,H,W] distinct frames; frame_index [B,12] long: window b's k-th frame is
        ``frames[frame_index[b, k]]``."""
        return self._run(frames, frame_index, motions, command, "shared")

    def forward_pooled(self, pooled: torch.Tensor, frame_index: torch.Tensor, motions: torch.Tensor,
                       command: torch.Tensor) -> TrajectoryOutput:
        """pooled [F,P]: trunk features of distinct frames (a frozen trunk's cache, ``encoder.pooled``);
        frame_index [B,12] as in ``forward_shared``. Runs the per-branch projections and generators."""
        return self._run(pooled, frame_index, motions, command, "pooled")

    # -- the pieces, for driving with a rolling feature buffer -------------------------------------
    def encode(self, branch: int, frames: torch.Tensor) -> torch.Tensor:
        """Per-frame features [F, D] of ``branch`` for frames [F,3,H,W] (use in eval mode)."""
        enc = self.branches[branch].encoder
        return enc(self.image_norm(frames))

    def decode(self, branch: int, features: torch.Tensor, motions: torch.Tensor) -> TrajectoryOutput:
        """Generator of ``branch`` on per-frame features [B,12,D] and raw motions [B,12,3]."""
        return self._to_units(self.branches[branch].generator(features, self.motion_norm(motions)))

    def _to_units(self, out: TrajectoryOutput) -> TrajectoryOutput:
        """Heads predict standardised outputs; scale them to metres and m/s with the training
        statistics in ``output_scale`` (identity until fitted). log_var shifts by 2 log(std)."""
        if not bool(self.output_scale.fitted):
            return out
        mean = self.output_scale.mean.view(FUTURE_POINTS, VALUES)
        std = self.output_scale.std.view(FUTURE_POINTS, VALUES)
        log_var = None if out.log_var is None else out.log_var + 2.0 * torch.log(std)
        return TrajectoryOutput(out.trajectory * std + mean, log_var, out.attention)

    # -- routing ----------------------------------------------------------------------------------
    def _run(self, frames, frame_index, motions, command, mode: str) -> TrajectoryOutput:
        """``mode``: "windows" (each window's frames), "shared" (distinct frames, counted per use) or
        "pooled" (``frames`` are already pooled trunk features)."""
        command = torch.as_tensor(command, device=motions.device).long().view(-1)
        if frame_index.shape[0] != command.shape[0] or motions.shape[0] != command.shape[0]:
            raise ValueError(f"batch sizes differ: frame windows {frame_index.shape[0]}, motions "
                             f"{motions.shape[0]}, commands {command.shape[0]}")
        present = torch.unique(command).tolist()
        bad = [c for c in present if not 0 <= c < len(COMMANDS)]
        if bad:
            raise ValueError(f"command ids must be in 0..{len(COMMANDS) - 1} {COMMANDS}, got {bad}")
        if len(present) == 1:
            return self._run_branch(present[0], frames, frame_index, motions, mode)
        pieces, order = [], []
        for c in present:
            sel = torch.nonzero(command == c).squeeze(1)
            pieces.append(self._run_branch(c, frames, frame_index[sel], motions[sel], mode))
            order.append(sel)
        inverse = torch.argsort(torch.cat(order))
        return TrajectoryOutput(*(None if parts[0] is None else torch.cat(parts)[inverse]
                                  for parts in zip(*pieces)))

    def _run_branch(self, c: int, frames, frame_index, motions, mode: str) -> TrajectoryOutput:
        enc = self.branches[c].encoder
        b, k = frame_index.shape
        if self.training and b < 2:
            raise ValueError(
                f"branch {c} ({COMMANDS[c]}) got {b} sample in training mode; its batch-norm layers need at "
                "least 2 per branch. Train on per-command batches (agents.train does) or call model.eval()")
        if mode == "pooled":
            pooled = frames[frame_index].float()                               # [b, k, P]
        elif mode == "shared":
            distinct, inverse = torch.unique(frame_index, return_inverse=True)
            multiplicity = torch.bincount(inverse.reshape(-1), minlength=distinct.numel())
            pooled = enc.pooled(self.image_norm(frames[distinct]), multiplicity.to(torch.float32))
            pooled = pooled[inverse]                                           # [b, k, P]
        else:
            flat = frame_index.reshape(-1)
            if flat.numel() == frames.shape[0] and torch.equal(flat, torch.arange(flat.numel(), device=flat.device)):
                window_frames = frames
            else:
                window_frames = frames[flat]
            pooled = enc.pooled(self.image_norm(window_frames)).view(b, k, -1)
        features = enc.project(pooled)
        return self._to_units(self.branches[c].generator(features, self.motion_norm(motions)))
