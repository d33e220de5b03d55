"""Learned agents for the closed-loop benchmark, in the ``vtg_gym.agent.Agent`` interface.

* ``TrajectoryAgent``: a trajectory model (VTGNet or any model of ``agents.train``) plans 3 s ahead
  from the camera, the ego motion and the command; ``TrajectoryTracker`` (pure pursuit + PID, gains per
  vehicle) drives along the plan. One CNN pass per control step (rolling feature buffer).
* ``ControlAgent``: an end-to-end control model (CILRS, CILRS++) maps the image, the speed and the
  command to steer, throttle and brake directly.

They see only the observation (image, speed, command, odometry) and, at reset, which vehicle they
drive (the public spec: the tracker needs its wheelbase and steering range), never the route.

    python -m vtg_gym.benchmark --agent vtgnet --agent-kwargs '{"checkpoint": "runs/vtgnet/best.pt"}'
    python -m vtg_gym.benchmark --agent cilrs --agent-kwargs '{"checkpoint": "runs/cilrs_pp/best.pt"}'
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from agents.closed_loop.tracker import TrajectoryTracker, YawRate, gains_for
from agents.data.frames import to_model_frames
from agents.driving.planner import planner_for
from agents.release import released
from agents.train.checkpoint import load_model


class TrajectoryAgent:
    """Drive by tracking a trajectory model's plan. ``last_plan`` and ``last_uncertainty`` (the mean
    predicted standard deviation of the plan's positions [m], or None) describe the latest step."""

    needs_camera = True

    def __init__(self, checkpoint: str = "", threads: int = 1):
        torch.set_num_threads(int(threads))
        checkpoint = checkpoint or str(released("vtgnet"))
        self.model, doc = load_model(checkpoint)
        self.model_name = doc["model"]["name"]
        try:
            self.planner = planner_for(self.model)
        except ValueError:
            raise ValueError(f"{checkpoint} holds {self.model_name!r}, not a trajectory model (use --agent cilrs)") from None
        self.tracker: TrajectoryTracker | None = None
        self.last_plan: np.ndarray | None = None
        self.last_uncertainty: float | None = None

    def reset(self, env: Any) -> None:
        spec = env.unwrapped.vehicle_spec
        self.tracker = TrajectoryTracker(spec, gains_for(spec), dt_s=env.unwrapped.config.dt)
        self.yaw_rate = YawRate(env.unwrapped.config.dt)
        self.planner.reset()

    def act(self, obs: dict[str, Any], info: dict[str, Any]) -> np.ndarray:
        if self.tracker is None:
            raise RuntimeError("call reset(env) before act()")
        x, y, yaw = (float(v) for v in obs["odometry"])
        speed = float(np.asarray(obs["speed"]).reshape(-1)[0])
        out = self.planner.step(obs["image"], x, y, yaw, speed, int(obs["command"]))
        plan = out.trajectory[0].double().numpy()
        self.last_plan = plan
        if out.log_var is not None:
            self.last_uncertainty = float(torch.exp(0.5 * out.log_var[0, :, :2]).mean())
        return self.tracker.act(plan, speed, self.yaw_rate.update(yaw))


class ControlAgent:
    """Drive with an end-to-end control model (CILRS / CILRS++)."""

    needs_camera = True

    def __init__(self, checkpoint: str = "", threads: int = 1, release: str = "cilrs"):
        torch.set_num_threads(int(threads))
        checkpoint = checkpoint or str(released(release))
        self.model, doc = load_model(checkpoint)
        self.model_name = doc["model"]["name"]
        if hasattr(self.model, "decode") or hasattr(self.model, "lane_head"):
            raise ValueError(f"{checkpoint} holds trajectory model {self.model_name!r} (use --agent vtgnet)")
        cfg = self.model.config
        self.size = (cfg.input_height, cfg.input_width)

    def reset(self, env: Any) -> None:
        pass

    @torch.no_grad()
    def act(self, obs: dict[str, Any], info: dict[str, Any]) -> np.ndarray:
        frame = to_model_frames(np.asarray(obs["image"])[None], *self.size)
        speed = torch.tensor([float(np.asarray(obs["speed"]).reshape(-1)[0])])
        out = self.model(frame, speed, torch.tensor([int(obs["command"])]))
        return out.action[0].double().numpy().astype(np.float32)


def cilrs_pp_agent(checkpoint: str = "", threads: int = 1) -> ControlAgent:
    """``--agent cilrs_pp``: a ControlAgent whose default checkpoint is the released CILRS++."""
    return ControlAgent(checkpoint, threads, release="cilrs_pp")
