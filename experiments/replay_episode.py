"""Drive one benchmark episode again and compare the agent's plan with the expert's, step by step.

    python -m experiments.replay_episode --agent vtgnet --agent-kwargs '{"checkpoint": "RUNS/vtgnet/best.pt"}' \
        --task TrainingConditions-Empty --index 2 --episodes-per-task 10 [--seed 0] [--out steps.csv]

A benchmark episode is fixed by its task, index, ``--episodes-per-task`` (which sets its weather) and
``--seed``, so any episode of a results directory can be driven again, identically, to see why it
failed. On every state the agent reaches, the privileged expert is asked what it would plan (the label
the trajectory models learn); it never drives. Printed every ``--every`` steps and while the steering
noise is active, and written per step to ``--out``:

* the state: time [s], command, lane offset [m, left +], heading error [deg], speed [m/s], noise;
* the agent's action (steer, throttle, brake);
* for agents with a plan (``last_plan``: VTGNet, the frame planner, ``expert_plan``): the lateral x
  [m, right +] of the agent's and the expert's plan 16 control steps (about 1.1 s) and 3 s ahead, their
  speeds 1 s ahead [m/s], and the agent's uncertainty where it has one [m];
* (in ``--out`` only) the slowest point of each plan [m/s], and the expert's obstacle decision: the
  speed the obstacles allow [m/s], the distance to the nearest blocker [m], why (``path``, ``sweep``,
  ``yield``, ``gate``), for whom (``pedestrian``, ``vehicle``) and the braking beyond comfortable it
  needs [m/s^2] (``experiments.reaction_time`` reads these); for agents with a tracker, the plan's speed
  at the tracker's preview (``plan_v_preview``, its speed target before any limit) [m/s] and the speed
  controller's integrated error (``speed_integral_m``) [m].

The outcome at the end is the benchmark's for the same episode. Per command, the mean |x difference|
at 1.1 s says where the plan leaves the expert's.
"""

from __future__ import annotations

import csv
import math
import sys
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from vtg_gym.expert.agent import ExpertDecision

if TYPE_CHECKING:
    from agents.closed_loop.tracker import TrajectoryTracker

POINT_1S = 7  # the plan's point 16 control steps ahead (about 1.1 s at 15 Hz)
COLUMNS = ("time_s", "command", "lane_offset_m", "heading_error_deg", "speed_m_s", "noise", "steer", "throttle",
           "brake", "plan_x_1s", "expert_x_1s", "plan_x_3s", "expert_x_3s", "plan_v_1s", "expert_v_1s", "sigma_m",
           "plan_v_min", "expert_v_min", "expert_obstacle_limit_m_s", "expert_obstacle_distance_m", "expert_reason",
           "expert_blocker", "expert_hard_decel_m_s2", "plan_v_preview", "speed_integral_m")


@dataclass
class ReplayConfig:
    """Drive one benchmark episode again, with the expert's plan beside the agent's."""

    task: str
    """The benchmark task (e.g. TrainingConditions-Empty)."""
    index: int
    """The episode's index within the task (the ep_NNNN of its results file)."""
    agent: str = "vtgnet"
    """Registered agent name or 'package.module:factory'."""
    agent_kwargs: str = "{}"
    """The agent's keyword arguments, a JSON object (e.g. its checkpoint)."""
    episodes_per_task: int = 60
    """The run's --episodes-per-task (it sets each index's weather)."""
    seed: int = 0
    """The run's --seed."""
    every: int = 5
    """Print every N-th control step (and every step with the noise active)."""
    out: str = ""
    """Write every step to this CSV file ('' = none)."""

    def __post_init__(self) -> None:
        from vtg_gym.benchmark.tasks import TASKS

        if self.task not in TASKS:
            raise ValueError(f"unknown task {self.task!r}; tasks are {list(TASKS)}")
        if not 0 <= self.index < self.episodes_per_task:
            raise ValueError(f"--index must be in 0..{self.episodes_per_task - 1} (--episodes-per-task "
                             f"{self.episodes_per_task}), got {self.index}")
        if self.every < 1:
            raise ValueError(f"--every must be >= 1, got {self.every}")


def step_row(obs: dict, info: dict, action: np.ndarray, plan: np.ndarray | None, expert_plan: np.ndarray,
             sigma: float | None, decision: ExpertDecision | None = None,
             tracker: TrajectoryTracker | None = None) -> dict[str, float | str]:
    """One step's columns (``COLUMNS``); plan columns are NaN for an agent without a plan. ``decision``:
    the shadowing expert's at this step (its obstacle limit, why, for whom, and the braking beyond
    comfortable it needs; NaN / '' without one). ``tracker``: the agent's, after it acted: the plan's
    speed at its preview (``plan_v_preview``, the speed target before any limit) and its speed
    controller's integrated error (``speed_integral_m``; ``ki_per_s2`` times it is added to the
    acceleration asked for); NaN without one."""
    nan = math.nan
    row = {"time_s": float(info["time_s"]), "command": int(obs["command"]),
           "lane_offset_m": float(info["lane_offset_m"]), "heading_error_deg": math.degrees(info["heading_error_rad"]),
           "speed_m_s": float(np.asarray(obs["speed"]).reshape(-1)[0]), "noise": int(bool(info.get("noise_active"))),
           "steer": float(action[0]), "throttle": float(action[1]), "brake": float(action[2]),
           "expert_x_1s": float(expert_plan[POINT_1S, 0]), "expert_x_3s": float(expert_plan[-1, 0]),
           "expert_v_1s": float(expert_plan[POINT_1S, 2]), "sigma_m": nan if sigma is None else float(sigma)}
    has = plan is not None
    row.update(plan_x_1s=float(plan[POINT_1S, 0]) if has else nan, plan_x_3s=float(plan[-1, 0]) if has else nan,
               plan_v_1s=float(plan[POINT_1S, 2]) if has else nan,
               plan_v_min=float(np.min(plan[:, 2])) if has else nan, expert_v_min=float(np.min(expert_plan[:, 2])))
    d = decision
    row.update(expert_obstacle_limit_m_s=float(d.obstacle_limit_m_s) if d else nan,
               expert_obstacle_distance_m=float(d.obstacle_distance_m) if d else nan,
               expert_reason=d.reason if d else "",
               expert_blocker=d.blocker.kind.name.lower() if d and d.blocker is not None else "",
               expert_hard_decel_m_s2=float(d.required_decel_m_s2) if d else nan)
    tracked = tracker is not None and has
    row.update(plan_v_preview=float(tracker.target_speed(plan, row["speed_m_s"])) if tracked else nan,
               speed_integral_m=float(tracker.speed.integral) if tracker is not None else nan)
    return row


def format_row(r: dict[str, float]) -> str:
    from vtg_gym.routing.command import Command

    return (f"{r['time_s']:6.2f} {Command(r['command']).name:>8} {r['lane_offset_m']:+6.2f} "
            f"{r['heading_error_deg']:+6.1f} {r['speed_m_s']:5.1f} {'*' if r['noise'] else ' '} "
            f"{r['steer']:+5.2f} {r['throttle']:4.2f} {r['brake']:4.2f} | {r['plan_x_1s']:+6.2f} "
            f"{r['expert_x_1s']:+6.2f} | {r['plan_x_3s']:+6.2f} {r['expert_x_3s']:+6.2f} | {r['plan_v_1s']:5.1f} "
            f"{r['expert_v_1s']:5.1f} | {r['sigma_m']:5.2f}")


HEADER = ("   t_s  command  off_m hdg_deg   v_m/s n steer  thr  brk |  x@1.1s agent/expert |  x@3s agent/expert "
          "| v@1s agent/expert | sigma_m")


def replay(cfg: ReplayConfig, echo=print, bench=None) -> tuple[dict, list[dict[str, float]]]:
    """Drive the episode; return its final ``info`` and every step's row. ``bench``: the run's own
    ``BenchmarkConfig`` (noise, route lengths) where it is not the default one of ``cfg``'s agent and seed."""
    from vtg_gym.agent import make_agent
    from vtg_gym.benchmark.runner import BenchmarkConfig, start_episode
    from vtg_gym.benchmark.tasks import task_episodes
    from vtg_gym.jobs.envs import EnvCache
    from vtg_gym.expert import ExpertAgent
    from vtg_gym.strict import json_object

    kwargs = json_object(cfg.agent_kwargs, "--agent-kwargs")
    if bench is None:
        bench = BenchmarkConfig(agent=cfg.agent, agent_kwargs=kwargs, seed=cfg.seed,
                                episodes_per_task=cfg.episodes_per_task)
    episode = task_episodes(cfg.task, bench.episodes_per_task, bench.seed)[cfg.index]
    agent = make_agent(bench.agent, **bench.agent_kwargs)
    envs = EnvCache()
    try:
        env, obs, info = start_episode(envs, agent, bench, episode)
        expert = ExpertAgent()
        expert.reset(env)
        s = episode.spec
        echo(f"{cfg.task} episode {cfg.index}: {s.town}, {s.vehicle}, {s.traffic}, {s.weather}, seed {s.seed}; "
             f"route {info['route_length_m']:.0f} m")
        echo(HEADER)
        rows: list[dict[str, float]] = []
        while True:
            action = np.asarray(agent.act(obs, info), dtype=float)
            expert.act(obs, info)
            row = step_row(obs, info, action, getattr(agent, "last_plan", None), expert.plan(),
                           getattr(agent, "last_uncertainty", None), expert.last, getattr(agent, "tracker", None))
            rows.append(row)
            if (len(rows) - 1) % cfg.every == 0 or row["noise"]:
                echo(format_row(row))
            obs, _, terminated, truncated, info = env.step(action.astype(np.float32))
            if terminated or truncated:
                return info, rows
    finally:
        envs.close()


def command_summary(rows: list[dict[str, float]]) -> list[tuple[str, int, float]]:
    """(command, steps, mean |agent x - expert x| at 1.1 s [m]) per command driven."""
    from vtg_gym.routing.command import Command

    out = []
    for c in Command:
        d = [abs(r["plan_x_1s"] - r["expert_x_1s"]) for r in rows if r["command"] == int(c)]
        if d:
            out.append((c.name, len(d), float(np.mean(d))))
    return out


def main(argv: list[str] | None = None) -> int:
    from agents.dataclass_cli import parse

    cfg = parse(ReplayConfig, argv, prog="python -m experiments.replay_episode")
    try:
        info, rows = replay(cfg)
    except (ValueError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"outcome: {info['outcome']} (collision: {info['collision']}) at {info['time_s']:.1f} s, "
          f"route {100 * info['route_completion']:.1f}% done, {info['noise_events']} perturbations")
    for name, n, mean in command_summary(rows):
        print(f"  {name:>8}: {n:4d} steps, mean |agent x - expert x| at 1.1 s {mean:.3f} m")
    if cfg.out:
        with open(cfg.out, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=COLUMNS)
            w.writeheader()
            w.writerows(rows)
        print(f"every step: {cfg.out}")
    return 0


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
