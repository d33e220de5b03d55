"""Monte Carlo dropout beside the plan: the model's own doubt, not the data's.

VTGNet's predicted sigma is data (aleatoric) uncertainty: trained by its heteroscedastic loss, it
is large where the expert's futures vary (pulling away, junctions), and it stays small in states the
model never saw, where it is wrong with confidence (``experiments.uncertainty``: 13% of the
failures flagged). The spread of plans drawn with dropout switched on (Gal & Ghahramani 2016) asks
instead how much the plan rests on weights the data did not pin down: model (epistemic)
uncertainty, which grows away from the training data.

    planner = McDropoutPlanner(model, samples=8, seed=0)   # an unfused VTGNet (or any windowed model)
    out = planner.step(image, x, y, yaw, speed, command)    # the plan, dropout off, as TrajectoryPlanner's
    planner.last_spread_m                                    # the spread of the 8 plans with dropout on [m]

The frame encoders' feature dropout (``feature_dropout``, before their projection) is the one VTGNet
trains with, so the rolling buffer keeps each frame's pooled trunk features and every sample draws
its own masks over the window's 12 frames; the trunk still runs once per new frame. The masks come
from a generator seeded with ``seed`` at every ``reset``: the same episode draws the same masks.
"""

from __future__ import annotations

import numpy as np
import torch

from agents.driving.planner import TrajectoryPlanner
from agents.trajectory.output import TrajectoryOutput


class McDropoutPlanner(TrajectoryPlanner):
    """A ``TrajectoryPlanner`` whose ``step`` also draws ``samples`` plans with feature dropout on and
    keeps their spread, ``last_spread_m``: the standard deviation over the samples of each point's
    x and y, averaged over the 22 points and both axes [m] (None before the first step)."""

    def __init__(self, model: torch.nn.Module, samples: int = 8, seed: int = 0, straight_history: bool = False,
                 current_frame_only: bool = False):
        if samples < 2:
            raise ValueError(f"Monte Carlo dropout needs at least 2 samples to spread, got {samples}")
        rates = {float(b.encoder.dropout.p) for b in model.branches}
        if rates == {0.0}:
            raise ValueError("this model's frame encoders have no feature dropout (feature_dropout 0): "
                             "Monte Carlo dropout has nothing to draw")
        self.samples = int(samples)
        self.seed = int(seed)
        self.rng = torch.Generator()
        self.last_spread_m: float | None = None
        super().__init__(model, straight_history, current_frame_only, fused=False)
        self.net = _PooledDecoder(model, self.samples, self.rng)
        self.reset()

    def _encode(self, branch: int, frames: torch.Tensor) -> torch.Tensor:
        """The frames' pooled trunk features (dropout and projection come per sample, in decode)."""
        return self.model.branches[branch].encoder.pooled(self.model.image_norm(frames))

    def reset(self) -> None:
        super().reset()
        self.rng.manual_seed(self.seed)
        self.last_spread_m = None

    @torch.no_grad()
    def step(self, image: np.ndarray, x: float, y: float, yaw: float, speed: float, command: int) -> TrajectoryOutput:
        out = super().step(image, x, y, yaw, speed, command)
        self.last_spread_m = self.net.spread_m
        return out


class _PooledDecoder:
    """``decode(branch, pooled[1,12,P], motions[1,12,3])``: the plan with dropout off (returned) and
    ``samples`` plans with dropout masks drawn from ``rng`` (their spread kept in ``spread_m``)."""

    def __init__(self, model: torch.nn.Module, samples: int, rng: torch.Generator):
        self.model = model
        self.samples = samples
        self.rng = rng
        self.spread_m: float | None = None

    def decode(self, branch: int, pooled: torch.Tensor, motions: torch.Tensor) -> TrajectoryOutput:
        enc = self.model.branches[branch].encoder
        out = self.model.decode(branch, enc.fc(pooled), motions)
        keep = 1.0 - float(enc.dropout.p)
        many = pooled.expand(self.samples, *pooled.shape[1:])
        masks = torch.bernoulli(torch.full(many.shape, keep), generator=self.rng) / keep
        plans = self.model.decode(branch, enc.fc(many * masks), motions.expand(self.samples, *motions.shape[1:]))
        self.spread_m = float(plans.trajectory[:, :, :2].std(dim=0).mean())
        return out
