"""Before a trajectory agent collided: did its plan slow down, and did the vehicle brake?

    python -m experiments.collision_response --run ~/vtg_runs/diag33/release [--run ... ] \\
        [--out experiments/results/collision_response]

A collision with traffic is either the plan's fault (it never slowed for what the expert would brake
for: a perception or learning problem) or the tracker's (the plan slowed, the vehicle did not in
time). The benchmark traces, per step, the speed and what a ``TrajectoryAgent`` reports
(``signals()``): ``plan_min_speed_m_s``, the slowest point of its 3 s plan, and ``brake``, the brake the
tracker applied. For each run and collision class this prints the medians over its collisions of
the speed at impact and 1 and 2 s before, the plan's slowest point 1 and 2 s before, and the share of
collisions whose plan asked for less than half the current speed, or whose tracker braked (above
``--brake``), at any step within ``--window`` s before. A run driven with a brake watch
(``brake_checkpoint``: its trace has ``brake_p`` and ``brake_alarm``) also gets the share of collisions
the watch alarmed before, within the window, and the median of its highest probability there; one
driven with a hazard watch (``hazard``: ``hazard_m`` and ``hazard_alarm``) the share it saw a road user
in the plan's corridor, and the share it alarmed, within the window.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from experiments.result_files import report_main
from vtg_gym.benchmark.runner import read_episodes


@dataclass
class CollisionResponseConfig:
    """Plan speed and braking before each collision of benchmark runs."""

    run: tuple[str, ...]
    """Benchmark output directories of a trajectory agent (each with episodes/<task>/ep_*.json)."""
    window: float = 3.0
    """Seconds before the collision to look for a slowing plan or a brake [s]."""
    brake: float = 0.05
    """A brake above this counts as braking (0..1)."""
    out: str = ""
    """Directory for collision_response.md and .json ('' = print only)."""

    def __post_init__(self) -> None:
        if not self.run:
            raise ValueError("--run needs at least one benchmark directory")
        if self.window <= 0:
            raise ValueError(f"--window must be > 0 s, got {self.window}")


def _at(t: np.ndarray, a: np.ndarray, t_query: float) -> float:
    return float(a[min(int(np.searchsorted(t, t_query)), len(a) - 1)])


def episode_response(ep: dict, window_s: float, brake_min: float) -> dict:
    """One collision episode's numbers (see the module doc)."""
    tr = ep["trace"]
    missing = [k for k in ("plan_min_speed_m_s", "brake") if k not in tr]
    if missing:
        raise ValueError(f"episode {ep['task']}/{ep['index']} has no {missing} trace: run the benchmark with a "
                         "trajectory agent of this version (agents.closed_loop.TrajectoryAgent.signals)")
    t = np.asarray(tr["time_s"], float)
    v = np.asarray(tr["speed"], float)
    plan = np.array([np.nan if x is None else x for x in tr["plan_min_speed_m_s"]], float)
    brake = np.array([0.0 if x is None else x for x in tr["brake"]], float)
    end = t[-1]
    w = t >= end - window_s
    out = {"class": ep["collision"], "speed_m_s": float(v[-1]), "speed_1s": _at(t, v, end - 1), "speed_2s": _at(t, v, end - 2),
           "plan_min_1s": _at(t, plan, end - 1), "plan_min_2s": _at(t, plan, end - 2),
           "plan_slowed": bool(np.any(plan[w] < 0.5 * v[w])), "braked": bool(np.any(brake[w] > brake_min))}
    if "brake_alarm" in tr:  # a brake watch drove beside the plan
        alarm = np.array([0.0 if x is None else x for x in tr["brake_alarm"]], float)
        p = np.array([np.nan if x is None else x for x in tr["brake_p"]], float)
        out["watch_alarmed"] = bool(np.any(alarm[w] > 0))
        out["watch_p_max"] = float(np.nanmax(p[w])) if np.isfinite(p[w]).any() else float("nan")
    if "hazard_alarm" in tr:  # a hazard watch drove beside the plan
        alarm = np.array([0.0 if x is None else x for x in tr["hazard_alarm"]], float)
        out["hazard_seen"] = any(x is not None for x, ok in zip(tr["hazard_m"], w) if ok)
        out["hazard_alarmed"] = bool(np.any(alarm[w] > 0))
    return out


def summarise(run: Path, window_s: float, brake_min: float) -> dict[str, dict]:
    """Per collision class: the count and the medians / shares over its episodes."""
    episodes = read_episodes(run)
    if not episodes:
        raise ValueError(f"{run} holds no episodes/<task>/ep_*.json: not a benchmark directory")
    rows = [episode_response(ep, window_s, brake_min) for ep in episodes if ep["outcome"] == "collision"]
    out = {}
    for cls in sorted({r["class"] for r in rows}):
        rs = [r for r in rows if r["class"] == cls]
        agg = {"collisions": len(rs)}
        for k in ("speed_m_s", "speed_1s", "speed_2s", "plan_min_1s", "plan_min_2s"):
            agg[k] = round(float(np.nanmedian([r[k] for r in rs])), 1)
        for k in ("plan_slowed", "braked"):
            agg[k] = round(float(np.mean([r[k] for r in rs])), 2)
        if all("watch_alarmed" in r for r in rs):
            agg["watch_alarmed"] = round(float(np.mean([r["watch_alarmed"] for r in rs])), 2)
            agg["watch_p_max"] = round(float(np.nanmedian([r["watch_p_max"] for r in rs])), 2)
        for k in ("hazard_seen", "hazard_alarmed"):
            if all(k in r for r in rs):
                agg[k] = round(float(np.mean([r[k] for r in rs])), 2)
        out[cls] = agg
    return out


def to_markdown(result: dict, cfg: CollisionResponseConfig) -> str:
    watch = any("watch_alarmed" in a for classes in result.values() for a in classes.values())
    hazard = any("hazard_alarmed" in a for classes in result.values() for a in classes.values())
    lines = ["# Before each collision: the plan's speed and the brake", "",
             f"Medians over the collisions of each class; `plan slowed`: share whose plan asked for under half "
             f"the current speed, `braked`: share whose tracker braked (> {cfg.brake}), within {cfg.window:g} s "
             "before." + (" `watch alarmed`: share whose brake watch alarmed in that window, and the median of "
                          "its highest probability there." if watch else "")
             + (" `hazard seen` / `hazard alarmed`: share whose hazard watch saw a road user in the plan's "
                "corridor / alarmed in that window." if hazard else ""), "",
             "| run | class | collisions | speed at impact / -1 s / -2 s [m/s] | plan's slowest -1 s / -2 s [m/s] "
             "| plan slowed | braked |" + (" watch alarmed | watch's highest p |" if watch else "")
             + (" hazard seen | hazard alarmed |" if hazard else ""),
             "|---|---|---|---|---|---|---|" + ("---|---|" if watch else "") + ("---|---|" if hazard else "")]
    for run, classes in result.items():
        for cls, a in classes.items():
            row = (f"| {run} | {cls} | {a['collisions']} | {a['speed_m_s']:g} / {a['speed_1s']:g} / {a['speed_2s']:g} "
                   f"| {a['plan_min_1s']:g} / {a['plan_min_2s']:g} | {a['plan_slowed']:.0%} | {a['braked']:.0%} |")
            if watch:
                row += (f" {a['watch_alarmed']:.0%} | {a['watch_p_max']:g} |" if "watch_alarmed" in a else " - | - |")
            if hazard:
                row += (f" {a['hazard_seen']:.0%} | {a['hazard_alarmed']:.0%} |" if "hazard_alarmed" in a else " - | - |")
            lines.append(row)
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    return report_main(CollisionResponseConfig, argv, "python -m experiments.collision_response", "collision_response",
                       lambda cfg: {Path(r).name: summarise(Path(r), cfg.window, cfg.brake) for r in cfg.run}, to_markdown)


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
