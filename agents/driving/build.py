"""The trajectory agent's planners, built from its options: which networks plan at each step, and how.

    options = PlannerOptions(ensemble_checkpoints=("a.pt", "b.pt"))   # checked here, before any loading
    built = build_planner("vtgnet.pt", options)
    built.planner.step(image, x, y, yaw, speed, command)             # -> TrajectoryOutput
    options.spread_signal                                             # "ensemble_spread_m" (or None)
    speed_planner, name = build_planner_beside("other.pt", options)  # a speed model, a member

One checkpoint plans with its own driving-time planner (``agents.driving.planner.planner_for``; VTGNet
with its fused copy unless ``fused`` is False). Around it, at most one of two ways to read the
model's own uncertainty: Monte Carlo dropout (``agents.driving.mc_dropout``, the same network with
its feature dropout on) or a deep ensemble (``agents.driving.ensemble``, further checkpoints beside
it). Either gives the plans' spread [m], which the agent traces and its safe-stop may read.
``TrajectoryAgent`` (``agents.closed_loop.drivers``) holds the options' documentation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch

from agents.driving.ensemble import EnsemblePlanner, check_drive
from agents.driving.fused_vtgnet import can_fuse
from agents.driving.mc_dropout import McDropoutPlanner
from agents.driving.planner import DRIVING_PLANNERS, planner_for
from agents.registry import get as get_model
from agents.train.checkpoint import load_model


@dataclass(frozen=True)
class PlannerOptions:
    """How the agent's plan is made (``TrajectoryAgent``'s options of the same names).

    straight_history, current_frame_only: windowed models only (``TrajectoryPlanner``).
    fused: None: VTGNet's fused inference copy where the model is the full VTGNet; True: fused or an
        error; False: the model's own forward.
    mc_dropout_samples: >= 2: plans drawn with feature dropout on, their spread traced (0: off).
    ensemble_checkpoints: further trajectory checkpoints planning beside the first ((): none).
    ensemble_drive: which of the ensemble's plans is driven (``agents.driving.ensemble.DRIVES``).
    """

    straight_history: bool = False
    current_frame_only: bool = False
    fused: bool | None = None
    mc_dropout_samples: int = 0
    ensemble_checkpoints: tuple[str, ...] = ()
    ensemble_drive: str = "first"

    def __post_init__(self) -> None:
        if isinstance(self.ensemble_checkpoints, str):
            raise ValueError(f"ensemble_checkpoints is a list of checkpoint paths, got the string "
                             f"{self.ensemble_checkpoints!r}")
        object.__setattr__(self, "ensemble_checkpoints", tuple(str(p) for p in self.ensemble_checkpoints))
        if self.ensemble_checkpoints and self.mc_dropout_samples:
            raise ValueError("ensemble_checkpoints and mc_dropout_samples both trace a plan spread: pick one")
        if check_drive(self.ensemble_drive, "ensemble_drive") != "first" and not self.ensemble_checkpoints:
            raise ValueError(f"ensemble_drive {self.ensemble_drive!r} needs ensemble_checkpoints (the other members)")
        if self.mc_dropout_samples and self.fused:
            raise ValueError("mc_dropout_samples plans with the unfused model (the fused copy has no dropout); "
                             "leave fused unset or pass fused=false")

    @property
    def spread_signal(self) -> str | None:
        """The name of the traced plan spread these options give [m], or None (a single plan)."""
        if self.ensemble_checkpoints:
            return "ensemble_spread_m"
        return "mc_spread_m" if self.mc_dropout_samples else None


@dataclass
class BuiltPlanner:
    """What ``build_planner`` made: the planner (``reset()``, ``step(...)``, and ``last_spread_m`` [m]
    where the options' ``spread_signal`` is set), the first checkpoint's model, its registry name and
    whether it plans fused."""

    planner: Any
    model: torch.nn.Module
    model_name: str
    fused: bool


def build_planner(checkpoint: str, options: PlannerOptions) -> BuiltPlanner:
    """The planner of trajectory checkpoint ``checkpoint`` under ``options``."""
    mc_samples = options.mc_dropout_samples
    model, name, task, fused = load_trajectory_model(checkpoint, False if mc_samples else options.fused)
    if mc_samples:
        if task != "trajectory":
            raise ValueError(f"mc_dropout_samples needs a windowed trajectory model; {checkpoint} holds {name!r}")
        planner = McDropoutPlanner(model, mc_samples, 0, options.straight_history, options.current_frame_only)
    else:
        planner = planner_for(model, task, options.straight_history, options.current_frame_only, fused)
    if options.ensemble_checkpoints:
        members = [planner] + [build_planner_beside(path, options)[0] for path in options.ensemble_checkpoints]
        planner = EnsemblePlanner(members, options.ensemble_drive)
    return BuiltPlanner(planner, model, name, fused)


def build_planner_beside(checkpoint: str, options: PlannerOptions) -> tuple[Any, str]:
    """(the driving-time planner, the model's registry name) of a further trajectory checkpoint beside the
    agent's own (a speed model, an ensemble member): the same history options, fused as ``options.fused``
    says, no dropout samples."""
    model, name, task, fused = load_trajectory_model(checkpoint, options.fused)
    return planner_for(model, task, options.straight_history, options.current_frame_only, fused), name


def load_trajectory_model(checkpoint: str, fused: bool | None) -> tuple[torch.nn.Module, str, str, bool]:
    """(model, its registry name, its task, whether to plan with its fused copy) of trajectory
    checkpoint ``checkpoint``; ``fused`` None: fused where the model is the full VTGNet."""
    model, doc = load_model(checkpoint)
    name = doc["model"]["name"]
    task = get_model(name).task
    if task not in DRIVING_PLANNERS:
        raise ValueError(f"{checkpoint} holds {name!r}, not a trajectory model (use --agent cilrs)")
    if fused is None:
        fused = can_fuse(model)
    elif fused and not can_fuse(model):
        raise ValueError(f"fused=True needs the full VTGNet (variant M0); {checkpoint} holds "
                         f"{name!r}: pass fused=false or leave it unset")
    return model, name, task, bool(fused)
