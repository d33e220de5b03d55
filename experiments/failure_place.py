"""Where on the route did each failure come: in a turn, just out of one, or on the straight; and did the
car drift off the lane centre before it, or leave it at once?

    python -m experiments.failure_place --run cilrs_pp=~/vtg_runs/runs/cilrs_pp [NAME=DIR ...] \\
        [--task Empty] [--out experiments/results/failure_place]

The benchmark traces, at every step, the command the agent drove with (``trace.command``) and the
car's distance from the route's centre line (``trace.lane_offset_m``, left positive). For every run
this tool puts each failed episode (collision, leaving the route, timeout) in the part of the route
where it ended (``vtg_gym.routing.route_parts``, the definition ``agents.train --turn-oversample``
trains harder on):

- ``left`` / ``right``: under a turn command (from 20 m before the junction to its end);
- ``after turn``: under ``straight`` within ``--after-turn-s`` of a turn command ending;
- ``straight``: the rest (lane following and straight through junctions).

Beside each part's share of the failures it prints that part's share of the route driven (metres of
route progress, successes included) and its failures per km, so a part that holds far more of the
failures than of the driving is where the agent fails; and the median speed of the driving in each
part (set an agent's against the expert's on the same episodes; it is over steps, so an episode that
stands still until its timeout weighs in with every one of its steps). The second table reads the lane offset of
each failure ``--lookback-s`` seconds before it ended and at the end, against the offset of all the
driving: a failure that comes after a slow drift has a large offset seconds before; a sudden one
does not.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from experiments.benchmark_traces import is_failure, load_episodes, named_runs
from experiments.result_files import report_main
from vtg_gym.outcome import failure_class
from vtg_gym.routing.route_parts import AFTER_TURN_S, PARTS, step_parts


@dataclass
class FailurePlaceConfig:
    """Failures set against the part of the route they came in, and the lane offset before them."""

    run: tuple[str, ...]
    """Benchmark output directories (each with episodes/<task>/ep_*.json), one table row each, as DIR
    (named by its last part) or NAME=DIR."""
    task: str = ""
    """Only the tasks whose name contains this ('' = every task; e.g. Empty or Dynamic)."""
    after_turn_s: float = AFTER_TURN_S
    """Seconds of ``straight`` after a turn command ended that still count as leaving the turn [s]."""
    lookback_s: tuple[float, ...] = (3.0, 1.0)
    """Seconds before each failure's end at which its lane offset is read [s], each positive."""
    out: str = ""
    """Directory for failure_place.md and .json ('' = print only)."""

    def __post_init__(self) -> None:
        if not self.run:
            raise ValueError("--run needs at least one benchmark directory")
        if self.after_turn_s < 0:
            raise ValueError(f"--after-turn-s must be >= 0 [s], got {self.after_turn_s}")
        if not self.lookback_s or any(s <= 0 for s in self.lookback_s):
            raise ValueError(f"--lookback-s must be positive [s], got {list(self.lookback_s)}")


def offset_before(time_s: np.ndarray, offset: np.ndarray, seconds: float) -> float | None:
    """|lane offset| ``seconds`` before the last step (None if the episode is shorter)."""
    t = time_s[-1] - seconds
    if t < time_s[0]:
        return None
    return float(abs(offset[np.searchsorted(time_s, t, side="right") - 1]))


def _median(values: list[float]) -> float | None:
    return round(float(np.median(values)), 2) if values else None


def summarise(run: Path, task: str = "", after_turn_s: float = AFTER_TURN_S, lookback_s: tuple[float, ...] = (3.0, 1.0)) -> dict:
    """One run: failures, route driven [km] and failures per km per part; the lane offset before each
    failure against the offset of all the driving."""
    fails = np.zeros(len(PARTS), int)
    metres = np.zeros(len(PARTS))
    by_class: dict[str, list[int]] = {}
    driving_offsets: list[np.ndarray] = []
    speeds: list[list[np.ndarray]] = [[] for _ in PARTS]
    before: dict[str, list[float]] = {f"{s:g} s before": [] for s in lookback_s}
    before["at the end"] = []
    failures = []
    eps = load_episodes(run, task, needs=("command", "lane_offset_m"))
    for ep in eps:
        tr = ep["trace"]
        t = np.asarray(tr["time_s"], float)
        offset = np.asarray(tr["lane_offset_m"], float)
        parts = step_parts(t, np.asarray(tr["command"], int), after_turn_s)
        progress = np.diff(np.asarray(tr["route_progress_m"], float), prepend=tr["route_progress_m"][0])
        metres += np.bincount(parts, weights=np.clip(progress, 0.0, None), minlength=len(PARTS))
        driving_offsets.append(np.abs(offset))
        speed = np.asarray(tr["speed"], float)
        for i in range(len(PARTS)):
            speeds[i].append(speed[parts == i])
        if not is_failure(ep):
            continue
        part = int(parts[-1])
        fails[part] += 1
        by_class.setdefault(failure_class(ep), [0] * len(PARTS))[part] += 1
        read = {f"{s:g} s before": offset_before(t, offset, s) for s in lookback_s}
        read["at the end"] = float(abs(offset[-1]))
        for key, value in read.items():
            if value is not None:
                before[key].append(value)
        failures.append({"task": ep["task"], "index": ep["index"], "class": failure_class(ep), "part": PARTS[part],
                         "time_s": float(t[-1]), **{k: None if v is None else round(v, 2) for k, v in read.items()}})
    all_offsets = np.concatenate(driving_offsets) if driving_offsets else np.zeros(0)
    n_fail, km = int(fails.sum()), metres / 1000.0
    return {"episodes": len(eps), "failures": n_fail, "parts": list(PARTS), "failures_per_part": fails.tolist(),
            "failure_share": (fails / max(n_fail, 1)).round(3).tolist(),
            "driven_km": km.round(3).tolist(), "driving_share": (metres / max(metres.sum(), 1e-9)).round(3).tolist(),
            "failures_per_km": [round(f / k, 2) if k > 0 else None for f, k in zip(fails, km)],
            "failures_by_class": by_class,
            "median_speed_m_s": [round(float(np.median(np.concatenate(v))), 1) if sum(map(len, v)) else None
                                 for v in speeds],
            "driving_offset_m": {"median": round(float(np.median(all_offsets)), 2),
                                 "p95": round(float(np.percentile(all_offsets, 95)), 2)},
            "failure_offset_median_m": {k: _median(v) for k, v in before.items()},
            "failure_list": failures}


def to_markdown(result: dict, cfg: FailurePlaceConfig) -> str:
    scope = f" (tasks containing {cfg.task!r})" if cfg.task else ""
    lines = [f"# Where the failures came{scope}: the part of the route, and the lane offset before", "",
             f"Parts: under a turn command (left, right); under straight within {cfg.after_turn_s:g} s of a turn "
             "command (after turn); the rest (straight). Each cell: the share of the run's failures that ended "
             "there, in brackets the share of the route driven there, then failures per km.", "",
             "| run | episodes | failures | " + " | ".join(PARTS) + " |", "|---|---|---|" + "---|" * len(PARTS)]
    for run, r in result.items():
        cells = [f"{f:.0%} ({d:.0%}), {'-' if k is None else f'{k:g}'}/km"
                 for f, d, k in zip(r["failure_share"], r["driving_share"], r["failures_per_km"])]
        lines.append(f"| {run} | {r['episodes']} | {r['failures']} | " + " | ".join(cells) + " |")
    lines += ["", "Failures by class and part (counts):", "", "| run | class | " + " | ".join(PARTS) + " |",
              "|---|---|" + "---|" * len(PARTS)]
    for run, r in result.items():
        for cls, counts in sorted(r["failures_by_class"].items()):
            lines.append(f"| {run} | {cls} | " + " | ".join(str(c) for c in counts) + " |")
    lines += ["", "Median speed [m/s] of all the driving in each part:", "", "| run | " + " | ".join(PARTS) + " |",
              "|---|" + "---|" * len(PARTS)]
    for run, r in result.items():
        lines.append(f"| {run} | " + " | ".join("-" if v is None else f"{v:g}" for v in r["median_speed_m_s"]) + " |")
    keys = [f"{s:g} s before" for s in cfg.lookback_s] + ["at the end"]
    lines += ["", "Median |lane offset| [m] of the failures before they ended, against all the driving:", "",
              "| run | driving: median | driving: 95th pct | " + " | ".join(f"failures: {k}" for k in keys) + " |",
              "|---|---|---|" + "---|" * len(keys)]
    for run, r in result.items():
        d, f = r["driving_offset_m"], r["failure_offset_median_m"]
        lines.append(f"| {run} | {d['median']:g} | {d['p95']:g} | "
                     + " | ".join("-" if f[k] is None else f"{f[k]:g}" for k in keys) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    return report_main(FailurePlaceConfig, argv, "python -m experiments.failure_place", "failure_place",
                       lambda cfg: {name: summarise(d, cfg.task, cfg.after_turn_s, cfg.lookback_s) for name, d in named_runs(cfg.run)}, to_markdown)


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
