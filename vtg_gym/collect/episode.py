"""Recording one episode: the agent drives the AddNoise-wrapped env and every step is kept.

Step ``t`` holds the observation at ``t`` (image, ego pose and speed, command, lane offset...) and
what was done at ``t``: the applied action (noise included, after the env's clipping), the labeller's
own action (the label), the labeller's plan (the trajectory label), the noise flag, who drove, the
contact class of that step and its reward. The terminal observation is stored once as ``final/*``.

Usually the expert drives and labels. For DAgger another agent (a learner) drives and the expert, acting
on every step alongside it, labels the states the learner reaches; with a takeover threshold the
expert drives whenever the learner strays too far, until the ego is back on its lane.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from vtg_gym.agent import Agent, EpisodeDescription, make_agent, needs_privileged
from vtg_gym.jobs.envs import EnvCache
from vtg_gym.collect.plan import CollectConfig, EpisodeSpec
from vtg_gym.dataset.store import episode_path, write_episode
from vtg_gym.collision import CollisionClass
from vtg_gym.jobs.recording import EpisodeRecorder, RecordConfig

_COLLISION_CODE = {c.label: int(c) for c in CollisionClass}


@dataclass
class WorkerState:
    """What a worker keeps between episodes: its env, its agent and (DAgger) its labeller."""

    envs: EnvCache
    agent: Agent
    labeller: Agent | None = None

    def close(self) -> None:
        self.envs.close()


@dataclass(frozen=True)
class Takeover:
    """When the labeller takes the wheel from the agent (0 ``offset_m``: never): when the agent is more
    than ``offset_m`` from the lane centre, or the labeller brakes hard (``brake_on``) and the agent
    does not (``brake_gap`` less); it hands back once the ego has been within ``offset_m / 4`` and
    0.1 rad of its lane, with the labeller not braking, for ``hold_s``."""

    offset_m: float = 0.0
    hold_s: float = 1.0
    brake_on: float = 0.3
    brake_gap: float = 0.2

    def update(self, taken: bool, calm_s: float, info: dict[str, Any], label: np.ndarray, mine: np.ndarray,
               dt: float) -> tuple[bool, float]:
        """(labeller drives, seconds calm) after a step with ``info``; ``label`` and ``mine`` are the
        labeller's and the agent's actions for the next step."""
        if self.offset_m <= 0:
            return False, 0.0
        off, head = abs(float(info["lane_offset_m"])), abs(float(info["heading_error_rad"]))
        if not taken:
            late_brake = label[2] >= self.brake_on and mine[2] < label[2] - self.brake_gap
            return bool(off > self.offset_m or late_brake), 0.0
        calm_s = calm_s + dt if (off < self.offset_m / 4 and head < 0.1 and label[2] < 0.05) else 0.0
        return calm_s < self.hold_s, calm_s


def drive(env, agent: Agent, seed: int, record_images: bool = True, weather: str | None = None,
          labeller: Agent | None = None, takeover: Takeover = Takeover(),
          on_frame: Callable[[Any, Any, dict[str, Any]], None] | None = None,
          ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], dict[str, Any]]:
    """Run one episode from ``env.reset(seed=seed)`` (in ``weather`` if given); return (steps, final
    observation, last info). ``labeller`` (default: ``agent`` itself) gives the labels; a labeller
    with a ``plan()`` method (the expert) also gives the trajectory label ``expert_plan``. Both are
    reset with the episode's :class:`~vtg_gym.agent.EpisodeDescription`; an agent with
    ``needs_privileged`` needs ``env`` made with ``privileged_info=True``.
    ``on_frame(env, obs, info)`` (a video recorder) sees the reset and every step; it only reads."""
    obs, info = env.reset(seed=seed, options={"weather": weather} if weather else None)
    episode = EpisodeDescription.of(env)
    agent.reset(episode)
    if labeller is not None and labeller is not agent:
        labeller.reset(episode)
    else:
        labeller = agent
    if on_frame is not None:
        on_frame(env, obs, info)
    planner = getattr(labeller, "plan", None)
    rows: dict[str, list] = {k: [] for k in ("image", "position", "yaw", "speed", "command", "action", "expert_action",
                                             "noise", "collision", "lane_offset", "heading_error",
                                             "route_completion", "reward", "time", "expert_plan", "driver", "odometry",
                                             "semantic")}
    taken, calm_s, dt = False, 0.0, float(env.unwrapped.config.dt)
    while True:
        label = np.asarray(labeller.act(obs, info), dtype=np.float32)
        if planner is not None:
            rows["expert_plan"].append(planner())
        if labeller is agent:
            act, who = label, 0
        else:  # the agent sees every step, also while the labeller drives (it keeps its own history)
            mine = np.asarray(agent.act(obs, info), dtype=np.float32)
            if rows["time"]:  # hand over (or back) on what the last step led to
                taken, calm_s = takeover.update(taken, calm_s, info, label, mine, dt)
            act, who = (label, 0) if taken else (mine, 1)
        rows["driver"].append(who)
        nobs, reward, terminated, truncated, ninfo = env.step(act)
        if on_frame is not None:
            on_frame(env, nobs, ninfo)
        if record_images:
            rows["image"].append(obs["image"])
        if "semantic" in info:  # the env labels its frames (semantic_labels=True)
            rows["semantic"].append(info["semantic"])
        rows["position"].append(info["position"])
        rows["yaw"].append(info["yaw"])
        rows["speed"].append(info["speed"])
        rows["command"].append(obs["command"])
        rows["odometry"].append(obs["odometry"])
        rows["action"].append(ninfo["action_applied"])
        rows["expert_action"].append(label)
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
             "command": obs["command"], "odometry": obs["odometry"]}
    return steps, final, info


def video_path(out: str | Path, episode_id: int) -> Path:
    """Where ``--record`` puts an episode's video: beside its ``.npz``."""
    return episode_path(out, episode_id).with_suffix(".mp4")


def record_episode(spec: EpisodeSpec, setup: tuple[str, CollectConfig, RecordConfig], state: WorkerState | None):
    """Pool job: record ``spec`` into the dataset at ``setup[0]`` (and its video, if ``setup[2]`` keeps
    it); return its summary and the worker state."""
    out, cfg, record = setup
    if state is None:
        state = WorkerState(EnvCache(), make_agent(cfg.agent, **cfg.agent_kwargs),
                            make_agent(cfg.labeller) if cfg.dagger else None)
    h, w = cfg.resolution
    # The weather is chosen per reset, so one env serves every weather of a town/vehicle/traffic.
    env = state.envs.get(cfg.noise_config, town=spec.town, vehicle=spec.vehicle, traffic=spec.traffic,
                         camera={"height": h, "width": w}, route_length_m=tuple(cfg.route_length_m),
                         camera_enabled=True, semantic_labels=cfg.semantic,
                         privileged_info=any(map(needs_privileged, (state.agent, state.labeller))),
                         **({"render_mode": "rgb_array"} if record.enabled else {}))
    t0 = time.perf_counter()
    recorder = EpisodeRecorder(video_path(out, spec.episode_id), env.metadata["render_fps"]) if record.enabled else None
    on_frame = None if recorder is None else (lambda e, o, i: recorder.frame(e, o, i, state.agent))
    try:
        steps, final, info = drive(env, state.agent, spec.seed, weather=spec.weather, labeller=state.labeller,
                                   takeover=Takeover(cfg.takeover_offset_m, cfg.takeover_s), on_frame=on_frame)
    except BaseException:
        if recorder is not None:
            recorder.close(keep=False)
        raise
    video = recorder is not None and recorder.close(keep=record.keeps(info["outcome"])) is not None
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
    if cfg.dagger:
        attrs["labeller"] = cfg.labeller
        attrs["agent_steps"] = int(steps["driver"].sum())
    write_episode(out, spec.episode_id, steps, attrs, final=final)
    attrs["episode_id"] = spec.episode_id
    attrs["wall_s"] = time.perf_counter() - t0
    attrs["video"] = video
    return attrs, state
