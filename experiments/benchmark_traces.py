"""Reading the per-step traces of benchmark runs, for the failure studies (failure_timing, failure_place).

A run is a ``python -m vtg_gym.benchmark --out DIR`` directory: ``DIR/episodes/<task>/ep_*.json``, each
with its ``trace`` (see ``vtg_gym.benchmark.runner``). On a command line a run is ``DIR`` (named by its
last part) or ``NAME=DIR``.
"""

from __future__ import annotations

from pathlib import Path

from vtg_gym.benchmark.runner import read_episodes

#: The outcomes that count as failures (everything but ``success``).
FAILURES = ("collision", "off_route", "timeout")


def named_runs(args: tuple[str, ...] | list[str]) -> list[tuple[str, Path]]:
    """``NAME=DIR`` or ``DIR`` arguments as (name, path) pairs; the names must differ."""
    runs = [(a.split("=", 1)[0], Path(a.split("=", 1)[1])) if "=" in a else (Path(a).name, Path(a)) for a in args]
    names = [name for name, _ in runs]
    if len(set(names)) != len(names):
        raise ValueError(f"--run needs distinct names (give NAME=DIR), got {names}")
    return runs


def load_episodes(run: Path, task: str = "", needs: tuple[str, ...] = ()) -> list[dict]:
    """The episodes of ``run`` whose task name contains ``task``, each with a trace holding ``needs``.

    Raises ``ValueError`` naming the problem: not a benchmark directory, no such task, or episodes
    recorded by a version of the benchmark that did not trace one of ``needs``."""
    eps = read_episodes(run)
    if not eps:
        raise ValueError(f"{run} holds no episodes/<task>/ep_*.json: not a benchmark directory")
    eps = [ep for ep in eps if task in ep["task"]]
    if not eps:
        raise ValueError(f"{run} has no episode of a task containing {task!r}")
    for key in needs:
        missing = [f"{ep['task']}/{ep['index']}" for ep in eps if key not in ep.get("trace", {})]
        if missing:
            raise ValueError(f"{run}: episodes {missing[:3]} have no {key} trace: rerun them with this version of "
                             "python -m vtg_gym.benchmark")
    return eps


def is_failure(ep: dict) -> bool:
    return not ep["success"] and ep["outcome"] in FAILURES


