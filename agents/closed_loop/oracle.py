"""``ExpertPlanAgent``: the expert's own plan, tracked like a network's plan (the tracker check).

Each step the privileged expert decides as usual, but instead of its action the agent drives by the
trajectory the expert intends (``vtg_gym.expert.plan``: the label trajectory models learn) through the
same ``TrajectoryTracker`` that drives VTGNet. A perfect trajectory network would drive like this; if it
fails a task, the tracker or the label is to blame, not the network.

    python -m vtg_gym.benchmark --agent expert_plan
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from agents.closed_loop.tracker import TrajectoryTracker, YawRate, gains_for
from vtg_gym.agent import EpisodeDescription, describe
from vtg_gym.expert import ExpertAgent


class ExpertPlanAgent:
    """Track the expert's plan with the per-vehicle tracker. ``last_plan`` is the latest plan [22, 3]."""

    needs_camera = False
    needs_privileged = True

    def __init__(self, **expert_options: Any):
        self.expert = ExpertAgent(**expert_options)
        self.tracker: TrajectoryTracker | None = None
        self.last_plan: np.ndarray | None = None

    def reset(self, episode: EpisodeDescription | Any) -> None:
        """Start an episode: ``episode`` is its description (or, the older call, the env)."""
        self.expert.reset(episode)
        desc = describe(episode)
        # the expert plans in this vehicle's own frame: no camera-mount shift
        gains = dataclasses.replace(gains_for(desc.vehicle), plan_origin_m=0.0)
        self.tracker = TrajectoryTracker(desc.vehicle, gains, dt_s=desc.dt_s)
        self.yaw_rate = YawRate(desc.dt_s)

    def act(self, obs: dict[str, Any], info: dict[str, Any]) -> np.ndarray:
        if self.tracker is None:
            raise RuntimeError("call reset(episode) before act()")
        self.expert.act(obs, info)
        self.last_plan = self.expert.plan()
        speed = float(np.asarray(obs["speed"]).reshape(-1)[0])
        yaw_rate = self.yaw_rate.update(float(obs["odometry"][2]))
        return self.tracker.act(self.last_plan.astype(np.float64), speed, yaw_rate)
