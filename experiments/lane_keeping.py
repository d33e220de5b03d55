"""How far each run's vehicle strays from its lane: in its turns, and after a steering perturbation.

    python -m experiments.lane_keeping --run release=~/vtg_runs/place/vtgnet_here fused=DIR [NAME=DIR ...] \\
        [--task Empty] [--out experiments/results/plan_fusion/lane_keeping]

It reads the per-step traces of benchmark runs (``trace.command``, ``trace.lane_offset_m``, left positive,
``trace.noise``, ``trace.speed``) and prints, per run and task:

- **turn cut**: for every stretch under a left (right) command, the largest offset towards the
  inside of the turn, to the left (right) of the route's centre line; the median over the stretches
  [m]. A vehicle tracking the route's own centre line cuts its turns by the tracker's corner cutting
  only (``expert_plan``, the expert's plan tracked, gives that floor);
- **turn speed**: the median speed of the moving steps (above 1 m/s) under each turn command [m/s];
- **kick drift**: for every steering perturbation that starts on the straight (the command was
  ``straight`` from 2 s before it to 3 s after it), how much farther from the centre line the vehicle
  got within 3 s of its start than it was at its start; the median and the 90th percentile [m]. A
  plan that steers back holds it small.

Set a trajectory agent against ``expert_plan`` on the same episodes (``--seed``, ``--episodes-per-task``):
where the agent strays farther, its plans, not the tracker, carry the vehicle off the lane.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from experiments.benchmark_traces import load_episodes, named_runs
from experiments.result_files import report_main
from vtg_gym.routing.command import Command

KICK_WINDOW_S = 3.0   # how long after a perturbation starts its drift is read [s]
KICK_STRAIGHT_S = 2.0  # the command must be straight this long before a perturbation to count [s]
MOVING_M_S = 1.0      # slower steps do not count towards the turn speed [m/s]


@dataclass
class LaneKeepingConfig:
    """How far from its lane each run's vehicle gets in its turns and after a perturbation."""

    run: tuple[str, ...]
    """Benchmark output directories (each with episodes/<task>/ep_*.json), as DIR (named by its last
    part) or NAME=DIR."""
    task: str = ""
    """Only the tasks whose name contains this ('' = every task)."""
    out: str = ""
    """Directory for lane_keeping.md and .json ('' = print only)."""

    def __post_init__(self) -> None:
        if not self.run:
            raise ValueError("--run needs at least one benchmark directory")


def stretches(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) of every unbroken run of True in ``mask``."""
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))


def turn_cuts(command: np.ndarray, offset: np.ndarray, turn: Command) -> list[float]:
    """The largest offset towards the inside of each stretch under ``turn`` [m] (left positive)."""
    side = 1.0 if turn == Command.LEFT else -1.0
    return [float(np.max(side * offset[a:b])) for a, b in stretches(command == turn)]


def kick_drifts(command: np.ndarray, offset: np.ndarray, noise: np.ndarray, dt_s: float) -> list[float]:
    """For each perturbation starting on the straight, max |offset| within ``KICK_WINDOW_S`` minus
    |offset| at its start [m]."""
    window, before = int(round(KICK_WINDOW_S / dt_s)), int(round(KICK_STRAIGHT_S / dt_s))
    out = []
    for a, _ in stretches(noise.astype(bool)):
        lo, hi = a - before, a + window
        if lo < 0 or hi > len(offset) or not np.all(command[lo:hi] == Command.STRAIGHT):
            continue
        out.append(float(np.max(np.abs(offset[a:hi])) - abs(offset[a])))
    return out


def _median(values: list[float]) -> float | None:
    return float(np.median(values)) if values else None


def run_rows(name: str, run: Path, task: str) -> list[dict]:
    eps = load_episodes(run, task, needs=("command", "lane_offset_m", "noise", "speed", "time_s"))
    rows = []
    for task_name in sorted({ep["task"] for ep in eps}):
        cut = {Command.LEFT: [], Command.RIGHT: []}
        speed = {Command.LEFT: [], Command.RIGHT: []}
        drift: list[float] = []
        for ep in (e for e in eps if e["task"] == task_name):
            t = ep["trace"]
            command, offset = np.asarray(t["command"]), np.asarray(t["lane_offset_m"], float)
            v, time_s = np.asarray(t["speed"], float), np.asarray(t["time_s"], float)
            dt_s = float(np.median(np.diff(time_s))) if len(time_s) > 1 else 1.0 / 15.0
            for turn in cut:
                cut[turn] += turn_cuts(command, offset, turn)
                speed[turn] += v[(command == turn) & (v > MOVING_M_S)].tolist()
            drift += kick_drifts(command, offset, np.asarray(t["noise"]), dt_s)
        rows.append({"run": name, "task": task_name, "episodes": sum(e["task"] == task_name for e in eps),
                     "left_cut_m": _median(cut[Command.LEFT]), "right_cut_m": _median(cut[Command.RIGHT]),
                     "left_speed_m_s": _median(speed[Command.LEFT]), "right_speed_m_s": _median(speed[Command.RIGHT]),
                     "kicks": len(drift), "kick_drift_median_m": _median(drift),
                     "kick_drift_p90_m": float(np.percentile(drift, 90)) if drift else None})
    return rows


def compute(cfg: LaneKeepingConfig) -> list[dict]:
    return [row for name, run in named_runs(cfg.run) for row in run_rows(name, run, cfg.task)]


def render(rows: list[dict], cfg: LaneKeepingConfig) -> str:
    def f(v: float | None) -> str:
        return "-" if v is None else f"{v:.2f}"

    lines = ["# Lane keeping: turn cuts, turn speeds and the drift after a perturbation", "",
             "Turn cut: the median over the turns of the largest offset towards the turn's inside [m]; turn speed: "
             f"the median moving speed under the command [m/s]; kick drift: how much farther off the centre line the "
             f"vehicle got within {KICK_WINDOW_S:g} s of a perturbation on the straight [m], median and 90th percentile.",
             "", "| run | task | episodes | left cut | right cut | left speed | right speed | kicks | kick drift median | kick drift p90 |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['run']} | {r['task']} | {r['episodes']} | {f(r['left_cut_m'])} | {f(r['right_cut_m'])} | "
                     f"{f(r['left_speed_m_s'])} | {f(r['right_speed_m_s'])} | {r['kicks']} | "
                     f"{f(r['kick_drift_median_m'])} | {f(r['kick_drift_p90_m'])} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    return report_main(LaneKeepingConfig, argv, "python -m experiments.lane_keeping", "lane_keeping", compute, render)


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
