"""An ensemble beside the plan: how far other models' plans lie from the one driven.

VTGNet's predicted sigma is data (aleatoric) uncertainty: it is large where the expert's futures vary,
not where the model is wrong. A deep ensemble (Lakshminarayanan et al. 2017) asks instead whether
models trained on other data, or from another start, agree on this state: where they part, the
plan rests on what one model's data happened to teach, model (epistemic) uncertainty. A member
fine-tuned on DAgger rounds the first member drove (the expert's labels on the states it reaches)
disagrees with it most where those labels corrected it.

    planner = EnsemblePlanner([release_planner, finetune_planner])  # any TrajectoryPlanner-likes
    out = planner.step(image, x, y, yaw, speed, command)             # the first member's plan
    planner.last_spread_m                                             # the members' spread [m]

Every member plans every step from the same observation (one CNN pass per member and step).
``drive="first"`` (the default) returns the first member's plan, so the driving is that member's
alone and the spread only watches; ``drive="mean"`` returns the ensemble's prediction: the members'
mean plan, with the mixture's variance (the mean of the members' predicted variances plus the
variance of their means, as Lakshminarayanan et al. combine a deep ensemble); ``drive="mean_path"``
the members' mean path at the first member's speeds (and its speed variances); ``drive="min_speed"``
the first member's path at, point by point, the slowest speed any member plans there: the cautious
reading, which stops where one member stops.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from agents.trajectory.output import TrajectoryOutput


def check_drive(drive: str, name: str = "ensemble drive") -> str:
    """``drive`` if it is one of ``DRIVES``, else a ValueError that calls it ``name`` and names the choices."""
    if drive not in DRIVES:
        raise ValueError(f"unknown {name} {drive!r}; valid: {', '.join(DRIVES)}")
    return drive


class EnsemblePlanner:
    """``step`` plans with every member and returns the first's plan (``drive="first"``), their mean
    (``drive="mean"``), their mean path at the first's speeds (``drive="mean_path"``) or the first's path
    at the slowest member's speed at each point (``drive="min_speed"``); ``last_spread_m``: the standard
    deviation over the members of each point's x and y, averaged over the 22 points and both axes [m],
    as ``McDropoutPlanner`` measures its dropout plans (None before the first step)."""

    def __init__(self, members: Sequence[Any], drive: str = "first"):
        if len(members) < 2:
            raise ValueError(f"an ensemble needs at least 2 members to spread, got {len(members)}")
        self.members = list(members)
        self.drive = check_drive(drive)
        self.last_spread_m: float | None = None

    def reset(self) -> None:
        for m in self.members:
            m.reset()
        self.last_spread_m = None

    @torch.no_grad()
    def step(self, image: np.ndarray, x: float, y: float, yaw: float, speed: float, command: int) -> TrajectoryOutput:
        outs = [m.step(image, x, y, yaw, speed, command) for m in self.members]
        plans = torch.stack([o.trajectory.float() for o in outs])  # [members, B, 22, 3]
        self.last_spread_m = float(plans[:, 0, :, :2].std(dim=0).mean())
        return _DRIVES[self.drive](outs, plans)


def mean_output(outs: Sequence[TrajectoryOutput]) -> TrajectoryOutput:
    """The ensemble's prediction from its members' outputs: the mean plan; where every member predicts
    its variance, the mixture's, ``mean(sigma_i^2) + var(mu_i)``; the first member's attention."""
    return _mean(outs, torch.stack([o.trajectory.float() for o in outs]))


def _mean(outs: Sequence[TrajectoryOutput], plans: torch.Tensor) -> TrajectoryOutput:
    """``mean_output`` with the members' plans already stacked, [members, B, 22, 3]."""
    mean = plans.mean(dim=0)
    log_var = None
    if all(o.log_var is not None for o in outs):
        var = torch.stack([torch.exp(o.log_var.float()) for o in outs]).mean(dim=0) + plans.var(dim=0, unbiased=False)
        log_var = torch.log(var)
    return TrajectoryOutput(mean, log_var, outs[0].attention)


def _first(outs: Sequence[TrajectoryOutput], plans: torch.Tensor) -> TrajectoryOutput:
    return outs[0]


def _mean_path(outs: Sequence[TrajectoryOutput], plans: torch.Tensor) -> TrajectoryOutput:
    """The mean path (and its mixture variance) at the first member's speeds (and their variances)."""
    mean, first = _mean(outs, plans), outs[0]
    trajectory = torch.cat([mean.trajectory[..., :2], first.trajectory[..., 2:].float()], dim=-1)
    log_var = None if mean.log_var is None else torch.cat([mean.log_var[..., :2], first.log_var[..., 2:].float()], dim=-1)
    return TrajectoryOutput(trajectory, log_var, mean.attention)


def _min_speed(outs: Sequence[TrajectoryOutput], plans: torch.Tensor) -> TrajectoryOutput:
    """The first member's path and variances at each point's slowest speed over the members."""
    first = outs[0]
    trajectory = torch.cat([first.trajectory[..., :2].float(), plans[..., 2:].min(dim=0).values], dim=-1)
    return TrajectoryOutput(trajectory, first.log_var, first.attention)


#: What ``EnsemblePlanner.step`` returns, by its ``drive``: the first member's plan, the members' mean
#: plan, their mean path at the first member's speeds, or the first member's path at each point's
#: slowest speed of any member.
_DRIVES = {"first": _first, "mean": _mean, "mean_path": _mean_path, "min_speed": _min_speed}
DRIVES = tuple(_DRIVES)
