"""Videos of benchmark episodes (``--record failures|all``): the front camera (when the agent uses
it) beside the chase view, with the overlays of ``vtg_gym.render.overlay``, one MP4 per episode next
to its JSON (``episodes/<task>/ep_NNNN.mp4``). An agent that plans a trajectory has it drawn too: an
agent with ``last_plan`` (K x (x right, y forward [m], ...) from the vehicle's centre at its latest
``act``) and optionally ``last_plan_sigma_m`` (K,) gets its plan and a band of +-1 sigma; one with ``last_attention`` (its
weights over its past frames, VTGNet's 12) gets them as a strip of cells at the bottom left. Recording reads the env and never acts on it: the same
seeds give the same outcomes with and without it (tested)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vtg_gym.outcome import Outcome

RECORD_CHOICES = ("none", "failures", "all")
ROUTE_AHEAD_M = 40.0  #: how much of the route ahead is drawn [m]


@dataclass(frozen=True)
class RecordConfig:
    """``mode``: which episodes keep their video (none, failures, all); ``max_videos``: at most this many
    per run, the first in the run's episode order (0: no limit)."""

    mode: str = "none"
    max_videos: int = 0

    def __post_init__(self) -> None:
        if self.mode not in RECORD_CHOICES:
            raise ValueError(f"unknown --record {self.mode!r}; valid choices are {list(RECORD_CHOICES)}")
        if self.max_videos < 0:
            raise ValueError(f"--record-max must be >= 0, got {self.max_videos}")
        if self.max_videos and self.mode == "none":
            raise ValueError(f"--record-max {self.max_videos} has no effect without --record "
                             f"(one of {[m for m in RECORD_CHOICES if m != 'none']})")

    @property
    def enabled(self) -> bool:
        return self.mode != "none"

    def keeps(self, outcome: str) -> bool:
        return self.mode == "all" or (self.mode == "failures" and outcome != Outcome.SUCCESS)


class EpisodeRecorder:
    """Frames of one episode into ``path``: ``frame(env, obs, info)`` after the reset and every step."""

    def __init__(self, path: Path, fps: float):
        from vtg_gym.render.video import Mp4Writer

        self._writer = Mp4Writer(path, fps)
        self._pose: tuple[np.ndarray, float] | None = None  # the ego's pose at the previous frame

    def _draw_plan(self, chase: np.ndarray, base: Any, agent: Any) -> None:
        """The plan the agent made from the previous frame's observation, from the pose it had then."""
        from vtg_gym.envs.drive_env import CHASE_CAMERA
        from vtg_gym.geometry import from_body_frame
        from vtg_gym.render import overlay

        plan = getattr(agent, "last_plan", None)
        if plan is None or self._pose is None:
            return
        plan = np.asarray(plan, float)
        xy, yaw = self._pose
        sigma = getattr(agent, "last_plan_sigma_m", None)
        pose = base.chase_pose()
        if sigma is not None:
            for side in (-1.0, 1.0):
                band = plan[:, :2] + np.column_stack([side * np.asarray(sigma, float), np.zeros(len(plan))])
                world = from_body_frame(band, xy, yaw)
                uv, front = overlay.project_world(CHASE_CAMERA, pose, np.column_stack([world, np.full(len(world), 0.06)]))
                overlay.draw_path(chase, uv, front, overlay.BAND_RGB, 2)
        world = from_body_frame(plan[:, :2], xy, yaw)
        uv, front = overlay.project_world(CHASE_CAMERA, pose, np.column_stack([world, np.full(len(world), 0.08)]))
        overlay.draw_path(chase, uv, front, overlay.PLAN_RGB, 2)

    def frame(self, env: Any, obs: Any, info: dict[str, Any], agent: Any = None) -> None:
        """Draw this step (``image``) and append it to the video."""
        self._writer.write(self.image(env, obs, info, agent))

    def image(self, env: Any, obs: Any, info: dict[str, Any], agent: Any = None) -> np.ndarray:
        """The frame of this step: camera beside the chase view, with the overlays."""
        from vtg_gym.envs.drive_env import CHASE_CAMERA
        from vtg_gym.render import overlay

        base = env.unwrapped
        chase = np.array(env.render(), copy=True)
        route = base.route
        s = float(info.get("route_progress_m", 0.0))
        ahead = (route.s >= s) & (route.s <= s + ROUTE_AHEAD_M)
        if ahead.sum() >= 2:
            pts = np.column_stack([route.xy[ahead], np.full(int(ahead.sum()), 0.05)])
            uv, front = overlay.project_world(CHASE_CAMERA, base.chase_pose(), pts)
            overlay.draw_path(chase, uv, front, overlay.ROUTE_RGB)
        self._draw_plan(chase, base, agent)
        state = base.world.ego_state()
        self._pose = (np.asarray(state.position[:2], float), float(state.yaw))
        camera = obs.get("image") if isinstance(obs, dict) and base.config.camera_enabled else None
        image = overlay.compose(None if camera is None else np.asarray(camera), chase)
        overlay.draw_panel(image, overlay.panel_lines(info, base.config.target_speed_kmh))
        attention = getattr(agent, "last_attention", None)
        if attention is not None:
            overlay.draw_attention(image, attention)
        return image

    def close(self, keep: bool) -> Path | None:
        return self._writer.close(keep)
