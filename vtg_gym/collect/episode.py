"""Recording one episode: the agent drives the AddNoise-wrapped env and every step is kept.

Step ``t`` holds the observation at ``t`` (image, ego pose and speed, command, lane offset...) and
what was done at ``t``: the applied action (noise included, after the env's clipping), the agent's own
action (the label), the noise flag, the contact class of that step and its reward. The terminal
observation is stored once as ``final/*``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vtg_gym.agent import Agent, make_agent
from vtg_gym.collect.envs import EnvCache
from vtg_gym.collect.plan import CollectConfig, EpisodeSpec
from vtg_gym.dataset.store import write_episode
from vtg_gym.world.collision import CollisionClass

_COLLISION_CODE = {c.label: int(c) for c in CollisionClass}


@dataclass
class WorkerState:
    """What a worker keeps between episodes: its env and its agent."""

    envs: EnvCache
    agent: Agent

    def close(self) -> None:
        self.envs.close()


def drive(env, agent: Agent, seed: int, record_images: bool = True, weather: str | None = None
          ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], dict[str, Any]]:
    """Run one episode from ``env.reset(seed=seed)`` (in ``weather`` if given); return (steps, final
    observation, last info)."""
    obs, info = env.reset(seed=seed, options={"weather": weather} if weather else None)
    agent.reset(env)
    rows: dict[str, list] = {k: [] for k in ("image", "position", "yaw", "speed", "command", "action", "expert_action",
                                             "noise", "collision", "lane_offset", "heading_error",
                                             "route_completion", "reward", "time")}
    while True:
        act = np.asarray(agent.act(obs, info), dtype=np.float32)
        nobs, reward, terminated, truncated, ninfo = env.step(act)
        if record_images:
            rows["image"].append(obs["image"])
        rows["position"].append(info["position"])
        rows["yaw"].append(info["yaw"])
        rows["speed"].append(info["speed"])
        rows["command"].append(obs["command"])
        rows["action"].append(ninfo["action_applied"])
        rows["expert_action"].append(act)
        rows["noise"].append(ninfo["noise_active"])
        rows["collision"].append(_COLLISION_CODE[ninfo["collision"]])
        rows["lane_offset"].append(info["lane_offset_m"])
        rows["heading_error"].append(info["heading_error_rad"])
        rows["route_completion"].append(info["route_completion"])
        rows["reward"].append(reward)
        rows["time"].append(info["time_s"])
        obs, info = nobs, ninfo
        if terminated or truncated:
            break
    steps = {k: np.asarray(v) for k, v in rows.items() if v}
    final = {"image": obs["image"], "position": info["position"], "yaw": info["yaw"], "speed": info["speed"],
             "command": obs["command"]}
    return steps, final, info


def record_episode(spec: EpisodeSpec, setup: tuple[str, CollectConfig], state: WorkerState | None):
    """Pool job: record ``spec`` into the dataset at ``setup[0]``; return its summary and the worker state."""
    out, cfg = setup
    if state is None:
        state = WorkerState(EnvCache(), make_agent(cfg.agent))
    h, w = cfg.resolution
    # The weather is chosen per reset, so one env serves every weather of a town/vehicle/traffic.
    env = state.envs.get(cfg.noise_config, town=spec.town, vehicle=spec.vehicle, traffic=spec.traffic,
                         camera={"height": h, "width": w}, route_length_m=tuple(cfg.route_length_m),
                         camera_enabled=True)
    t0 = time.perf_counter()
    steps, final, info = drive(env, state.agent, spec.seed, weather=spec.weather)
    pos = steps["position"][:, :2]
    distance = float(np.linalg.norm(np.diff(np.concatenate([pos, final["position"][None, :2]]), axis=0), axis=1).sum())
    base = env.unwrapped
    cam = base.config.camera
    attrs = {
        "seed": spec.seed, "town": spec.town, "vehicle": spec.vehicle, "weather": info["weather"],
        "traffic": spec.traffic, "noise": cfg.noise, "outcome": info["outcome"], "dt": base.config.dt,
        "route_length": float(info["route_length_m"]),
        "camera": {"height": cam.height, "width": cam.width, "fov_deg": cam.fov_deg,
                   "mount_forward_m": base.vehicle_spec.camera.forward_m,
                   "mount_height_m": base.vehicle_spec.camera.height_m,
                   "pitch_deg": base.vehicle_spec.camera.pitch_deg},
        "agent": cfg.agent, "steps": int(len(steps["time"])), "distance_m": distance,
        "duration_s": float(len(steps["time"]) * base.config.dt),
        "route_completion": float(info["route_completion"]), "collision": info["collision"],
        "noise_period_s": cfg.noise_period_s if cfg.noise else None, "noise_events": int(info["noise_events"]),
        "noise_config": {k: getattr(cfg.noise_config, k) for k in ("period_s", "min_duration_s", "max_duration_s",
                                                                   "min_magnitude", "max_magnitude", "shape")},
        "condition_index": spec.index,
    }
    write_episode(out, spec.episode_id, steps, attrs, final=final)
    attrs["episode_id"] = spec.episode_id
    attrs["wall_s"] = time.perf_counter() - t0
    return attrs, state
