"""Closed-loop use of a trajectory model: camera frame + ego pose + command -> planned trajectory.

    planner = TrajectoryPlanner(model)          # a BranchedTrajectoryModel (VTGNet, ...), eval mode
    planner.reset()                             # at each episode start
    out = planner.step(image, x, y, yaw, speed, command)   # once per control step (15 Hz)

One CNN pass per step: frames and features live in a ``RollingFeatureBuffer``, poses in a
``MotionHistory``. ``out`` is a ``TrajectoryOutput`` for one sample (batch axis 1). Tracking the
trajectory (a PID per vehicle) is the caller's job.
"""

from __future__ import annotations

import numpy as np
import torch

from agents.data.frames import to_model_frames
from agents.driving.feature_buffer import RollingFeatureBuffer
from agents.driving.motion_history import MotionHistory
from agents.trajectory.output import TrajectoryOutput


class TrajectoryPlanner:
    """``straight_history=True`` feeds the model straight driving at the current speed instead of its
    observed past motion (what ``--history-dropout`` trains on): the plan then rests on the frames and
    the speed alone (a check of the copycat problem). ``current_frame_only=True`` fills all 12 frame
    slots with the current frame's features: with both, the model plans from the current frame and
    speed alone, as the frame planner does (a check of what the past frames do in closed loop).
    ``fused=True`` plans with ``agents.driving.fused_vtgnet.FusedVTGNet``, an inference-only copy of
    a VTGNet (batch norms folded, affine chains composed, TorchScript): the same plans up to float
    rounding in about half the time per step (``python -m experiments.bench_driving --fused``)."""

    def __init__(self, model: torch.nn.Module, straight_history: bool = False, current_frame_only: bool = False,
                 fused: bool = False):
        self.model = model.eval()
        self.fused = bool(fused)
        if self.fused:
            from agents.driving.fused_vtgnet import FusedVTGNet

            self.net = FusedVTGNet(model)
        else:
            self.net = self.model
        self.straight_history = bool(straight_history)
        self.current_frame_only = bool(current_frame_only)
        cfg = model.config
        self.size = (cfg.input_height, cfg.input_width)
        self.features = RollingFeatureBuffer(self._encode)
        self.motion = MotionHistory()

    def _encode(self, branch: int, frames: torch.Tensor) -> torch.Tensor:
        return self.net.encode(branch, frames)

    def reset(self) -> None:
        self.features.reset()
        self.motion.reset()

    @torch.no_grad()
    def step(self, image: np.ndarray, x: float, y: float, yaw: float, speed: float, command: int) -> TrajectoryOutput:
        """image uint8 [H,W,3] (any size: resized to the model's input); pose in the world frame."""
        frame = to_model_frames(np.asarray(image)[None], *self.size)[0]
        self.features.push(frame)
        self.motion.push(x, y, yaw, speed)
        feats = self.features.window(int(command)).unsqueeze(0)
        if self.current_frame_only:
            feats = feats[:, -1:].expand_as(feats)
        motions = torch.from_numpy(self.motion.window()).unsqueeze(0)
        if self.straight_history:
            from agents.train.tasks import straight_history

            motions = straight_history(motions, torch.ones(1, dtype=torch.bool))
        return self.net.decode(int(command), feats, motions)


class FramePlannerDriver:
    """The same ``step`` interface for a single-frame trajectory model (the frame planner): no history."""

    def __init__(self, model: torch.nn.Module):
        self.model = model.eval()
        cfg = model.config
        self.size = (cfg.input_height, cfg.input_width)

    def reset(self) -> None:
        pass

    @torch.no_grad()
    def step(self, image: np.ndarray, x: float, y: float, yaw: float, speed: float, command: int) -> TrajectoryOutput:
        frame = to_model_frames(np.asarray(image)[None], *self.size)
        out = self.model(frame, torch.tensor([float(speed)]), torch.tensor([int(command)]))
        return TrajectoryOutput(out.trajectory, None, None)


def _windowed_planner(model: torch.nn.Module, straight_history: bool, current_frame_only: bool,
                     fused: bool) -> TrajectoryPlanner:
    return TrajectoryPlanner(model, straight_history, current_frame_only, fused)


def _single_frame_planner(model: torch.nn.Module, straight_history: bool, current_frame_only: bool,
                          fused: bool) -> FramePlannerDriver:
    asked = [name for name, on in (("straight_history", straight_history),
                                   ("current_frame_only", current_frame_only), ("fused", fused)) if on]
    if asked:
        raise ValueError(f"{', '.join(asked)} apply to windowed models (VTGNet) only, not to "
                         f"{type(model).__name__} (a frame model: no history to change)")
    return FramePlannerDriver(model)


#: The driving-time planner of each trajectory model task (``agents.registry.ModelSpec.task``):
#: windowed ("trajectory": VTGNet, baselines) or single-frame ("frame": the frame planner).
DRIVING_PLANNERS = {"trajectory": _windowed_planner, "frame": _single_frame_planner}


def planner_for(model: torch.nn.Module, task: str, straight_history: bool = False,
                current_frame_only: bool = False, fused: bool = False) -> TrajectoryPlanner | FramePlannerDriver:
    """The driving-time planner of a trajectory model, by its registered ``task`` (``DRIVING_PLANNERS``).
    ``straight_history``, ``current_frame_only`` and ``fused`` change a windowed model's history or
    forward; for a single-frame model they are errors."""
    if task not in DRIVING_PLANNERS:
        raise ValueError(f"{type(model).__name__} ({task} model) is not a trajectory model")
    return DRIVING_PLANNERS[task](model, straight_history, current_frame_only, fused)
