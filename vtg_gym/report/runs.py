"""Benchmark run directories as the report reads them: the options (``benchmark.json``), the per-task
results (``results.json``) and every episode's JSON (outcome, weather, final position, trace, video)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vtg_gym.benchmark.runner import read_episodes
from vtg_gym.outcome import Outcome


@dataclass
class Run:
    label: str  #: the run directory's name (distinct per run)
    path: Path
    agent: str
    results: dict[str, Any]
    episodes: list[dict[str, Any]]

    @property
    def failures(self) -> list[dict[str, Any]]:
        return [e for e in self.episodes if e["outcome"] != Outcome.SUCCESS]


def load_run(path: str | Path) -> Run:
    """One run directory written by ``python -m vtg_gym.benchmark``; ValueError if it is not one."""
    path = Path(path)
    meta, results = path / "benchmark.json", path / "results.json"
    if not meta.is_file() or not results.is_file():
        raise ValueError(f"{path} is not a benchmark run directory (it needs benchmark.json and results.json)")
    episodes = read_episodes(path)
    return Run(path.resolve().name, path, json.loads(meta.read_text())["agent"], json.loads(results.read_text()),
               episodes)


def load_runs(paths: list[str]) -> list[Run]:
    """The runs, labelled by directory name (two runs of one name get ``name``, ``name_2``, ...)."""
    runs, seen = [], {}
    for p in paths:
        run = load_run(p)
        seen[run.label] = seen.get(run.label, 0) + 1
        if seen[run.label] > 1:
            run.label = f"{run.label}_{seen[run.label]}"
        runs.append(run)
    return runs
