"""When did each failure come: during a steering perturbation, in the seconds of recovery after one,
or in undisturbed driving?

    python -m experiments.failure_timing --run cilrs_pp=~/vtg_runs/table4_runs/cilrs_pp [NAME=DIR ...] \\
        [--out experiments/results/failure_timing]

AddNoise perturbs the steering every 5 s for 0.2-1 s, so most of an episode lies within a few
seconds of a perturbation, and a failure there need not be caused by it. This tool sets each
failure's time against the time at risk: for every run it counts the failed episodes (collisions,
leaving the route, timeouts; by the moment the episode ended) in bins of the time since the last
perturbation ended (``during`` one, ``0-2 s`` after, ... , ``none yet``) and prints, beside each
bin's share of the failures, its share of all the driving of the run (every step of every episode,
successes included). A bin that holds far more of the failures than of the driving is where the
agent fails: e.g. an agent that does not recover from the perturbation fails in the first seconds
after it. The benchmark traces the perturbation flag at every step (``trace.noise``), for every agent.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from experiments.benchmark_traces import is_failure, load_episodes, named_runs
from experiments.result_files import report_main
from vtg_gym.outcome import failure_class


@dataclass
class FailureTimingConfig:
    """Failures set against the time since the last steering perturbation, per benchmark run."""

    run: tuple[str, ...]
    """Benchmark output directories (each with episodes/<task>/ep_*.json), one table row each, as DIR
    (named by its last part) or NAME=DIR."""
    edges: tuple[float, ...] = (2.0, 5.0)
    """Upper edges of the bins after a perturbation ended [s], increasing (2 5: 0-2 s, 2-5 s, over 5 s)."""
    task: str = ""
    """Only the tasks whose name contains this ('' = every task; e.g. Empty or Dynamic)."""
    out: str = ""
    """Directory for failure_timing.md and .json ('' = print only)."""

    def __post_init__(self) -> None:
        if not self.run:
            raise ValueError("--run needs at least one benchmark directory")
        if not self.edges or any(e <= 0 for e in self.edges) or list(self.edges) != sorted(set(self.edges)):
            raise ValueError(f"--edges must be positive and strictly increasing [s], got {list(self.edges)}")


def bin_names(edges: tuple[float, ...]) -> list[str]:
    """``during``, ``0-2 s``, ``2-5 s``, ``over 5 s``, ``none yet`` for edges (2, 5)."""
    lows = (0.0,) + tuple(edges[:-1])
    return (["during"] + [f"{lo:g}-{hi:g} s" for lo, hi in zip(lows, edges)]
            + [f"over {edges[-1]:g} s", "none yet"])


def step_bins(time_s: np.ndarray, noise: np.ndarray, edges: tuple[float, ...]) -> np.ndarray:
    """The bin index (see ``bin_names``) of every step: 0 during a perturbation, then by the seconds
    since the last one ended, the last index before the first perturbation."""
    since = np.full(len(time_s), np.nan)
    ended = np.nan
    for i in range(len(time_s)):
        if noise[i]:
            since[i] = -1.0
            continue
        if i and noise[i - 1]:
            ended = time_s[i]
        since[i] = time_s[i] - ended  # nan before the first perturbation
    bins = np.where(np.isnan(since), len(edges) + 2, 0)
    after = ~np.isnan(since) & (since >= 0)
    bins[after] = 1 + np.searchsorted(np.asarray(edges), since[after], side="right")
    return bins


def summarise(run: Path, edges: tuple[float, ...], task: str = "") -> dict:
    """One run: failures and driving steps per bin, their shares, and the median speed at failure."""
    names = bin_names(edges)
    fail_counts = np.zeros(len(names), int)
    step_counts = np.zeros(len(names), int)
    by_outcome: dict[str, list[int]] = {}
    speeds = []
    eps = load_episodes(run, task, needs=("noise",))
    for ep in eps:
        tr = ep["trace"]
        bins = step_bins(np.asarray(tr["time_s"], float), np.asarray(tr["noise"], bool), edges)
        step_counts += np.bincount(bins, minlength=len(names))
        if is_failure(ep):
            fail_counts[bins[-1]] += 1
            by_outcome.setdefault(failure_class(ep), [0] * len(names))[bins[-1]] += 1
            speeds.append(float(tr["speed"][-1]))
    n_fail, n_steps = int(fail_counts.sum()), int(step_counts.sum())
    return {"episodes": len(eps), "failures": n_fail, "bins": names,
            "failures_per_bin": fail_counts.tolist(), "failure_share": (fail_counts / max(n_fail, 1)).round(3).tolist(),
            "driving_share": (step_counts / max(n_steps, 1)).round(3).tolist(),
            "failures_by_outcome": by_outcome,
            "median_speed_at_failure_m_s": round(float(np.median(speeds)), 1) if speeds else None}


def to_markdown(result: dict, cfg: FailureTimingConfig) -> str:
    names = bin_names(cfg.edges)
    scope = f" (tasks containing {cfg.task!r})" if cfg.task else ""
    lines = [f"# When the failures came{scope}: the time since the last steering perturbation ended", "",
             "Each cell: the share of the run's failures whose episode ended in that bin, and in brackets "
             "the share of all its driving (every step of every episode) that lies there.", "",
             "| run | episodes | failures | " + " | ".join(names) + " | speed at failure [m/s] |",
             "|---|---|---|" + "---|" * len(names) + "---|"]
    for run, r in result.items():
        cells = [f"{f:.0%} ({d:.0%})" for f, d in zip(r["failure_share"], r["driving_share"])]
        speed = "" if r["median_speed_at_failure_m_s"] is None else f"{r['median_speed_at_failure_m_s']:g}"
        lines.append(f"| {run} | {r['episodes']} | {r['failures']} | " + " | ".join(cells) + f" | {speed} |")
    lines += ["", "Failures by class and bin (counts):", "", "| run | class | " + " | ".join(names) + " |",
              "|---|---|" + "---|" * len(names)]
    for run, r in result.items():
        for cls, counts in sorted(r["failures_by_outcome"].items()):
            lines.append(f"| {run} | {cls} | " + " | ".join(str(c) for c in counts) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    return report_main(FailureTimingConfig, argv, "python -m experiments.failure_timing", "failure_timing",
                       lambda cfg: {name: summarise(d, cfg.edges, cfg.task) for name, d in named_runs(cfg.run)}, to_markdown)


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
