"""Choose a learned agent's checkpoint closed loop, on validation episodes the benchmark never uses.

    python -m experiments.select_checkpoint --candidate e1=RUNS/vtgnet/epoch_1.pt e2=RUNS/vtgnet/epoch_2.pt \
        [--agent vtgnet] [--tasks TASK ...] [--episodes-per-task 10] \
        [--seed 100] [--runs RUNS/select] [--workers 2] [--copy-best RUNS/vtgnet/selected.pt]

A lower validation loss need not drive better: on this suite VTGNet's third epoch lowered it from
2.87 to 2.30 and fell from 50% to 5% on Train Empty. So the checkpoint is chosen the way it is judged,
by driving, but on episodes of another seed (default 100; Table IV uses 0), so the choice is not
tuned on the test episodes, and on every task by default (a subset chose wrong: see
``DEFAULT_TASKS``). Each candidate runs the chosen tasks with ``python -m vtg_gym.benchmark``
into ``RUNS/<name>`` (resumable: a rerun skips finished episodes); the one with the highest mean
success over the tasks wins, ties broken by the mean route completion. The table is printed and
written to ``RUNS/selection.md``, the choice to ``RUNS/selection.json``.

Every candidate drives the same episodes, so each is also compared with the first one given (the
reference, e.g. the release) episode by episode: how many it succeeded on that the reference failed,
how many the other way, and the exact sign test's p of that split. At 10 episodes per task a mean
success several points apart is often a split like 7 to 4 (p = 0.55): noise, not a better model.
"""

from __future__ import annotations

import json
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path

from experiments.compare_runs import episode_successes, format_p, paired
from experiments.paths import portable
from vtg_gym.benchmark.tasks import TASKS
from vtg_gym.strict import json_object

#: Every task of the grid: choosing on two (Train Empty, NewVeh&Town Empty) picked VTGNet's epoch 4 at
#: 65 / 40 against the epoch soup's 55 / 40, and on the other four the soup won 35% to 12.5% (10 each).
DEFAULT_TASKS = tuple(TASKS)


@dataclass
class SelectConfig:
    """Closed-loop choice among checkpoints of one agent, on validation episodes."""

    candidate: tuple[str, ...]
    """NAME=CHECKPOINT of each candidate."""
    agent: str = "vtgnet"
    """The agent that drives each checkpoint (its factory takes ``checkpoint``)."""
    tasks: tuple[str, ...] = DEFAULT_TASKS
    """Benchmark tasks to choose on."""
    episodes_per_task: int = 10
    """Episodes per task and candidate."""
    seed: int = 100
    """Benchmark seed of the validation episodes (Table IV uses 0: keep them apart)."""
    runs: str = "runs/select"
    """One benchmark run directory per candidate, and the selection's table."""
    workers: int = 1
    """Benchmark worker processes."""
    copy_best: str = ""
    """Copy the chosen checkpoint here ('' = no copy)."""
    agent_kwargs: str = "{}"
    """Further keyword arguments for every candidate's agent, a JSON object."""
    quiet: bool = field(default=False)
    """No progress bars."""

    def __post_init__(self) -> None:
        names = []
        for c in self.candidate:
            name, sep, path = c.partition("=")
            if not sep or not name or not path:
                raise ValueError(f"--candidate takes NAME=CHECKPOINT, got {c!r}")
            if not Path(path).expanduser().is_file():
                raise ValueError(f"checkpoint of candidate {name!r} not found: {path}")
            names.append(name)
        if len(set(names)) != len(names):
            raise ValueError(f"candidate names must differ, got {names}")
        unknown = [t for t in self.tasks if t not in TASKS]
        if unknown:
            raise ValueError(f"unknown tasks {unknown}; tasks are {list(TASKS)}")
        if self.episodes_per_task < 1 or self.workers < 1:
            raise ValueError("--episodes-per-task and --workers must be >= 1")
        json_object(self.agent_kwargs, "--agent-kwargs")

    @property
    def candidates(self) -> dict[str, str]:
        """Candidate name -> checkpoint path (``~`` expanded)."""
        pairs = (c.partition("=") for c in self.candidate)
        return {name: str(Path(path).expanduser()) for name, _, path in pairs}


def score(results: dict[str, dict], tasks: tuple[str, ...]) -> tuple[float, float]:
    """(mean success rate, mean route completion) over ``tasks``: the order candidates are ranked by."""
    return (sum(results[t]["success_rate"] for t in tasks) / len(tasks),
            sum(results[t]["route_completion"] for t in tasks) / len(tasks))


def render_paired(pairs: dict[str, dict[str, float]], reference: str) -> list[str]:
    """The paired table's lines (none when there is a single candidate)."""
    if not pairs:
        return []
    lines = [f"Against `{reference}` on the same episodes (better: it succeeded where `{reference}` failed; "
             "worse: the other way; p: two-sided exact sign test):", "",
             "| candidate | episodes | better | worse | p |", "|---|---|---|---|---|"]
    lines += [f"| {name} | {d['episodes']} | {d['better']} | {d['worse']} | {format_p(d['p'])} |"
              for name, d in pairs.items()]
    return lines + [""]


def render(scores: dict[str, tuple[float, float]], results: dict[str, dict], cfg: SelectConfig, best: str,
           pairs: dict[str, dict[str, float]] | None = None) -> str:
    head = "| candidate | " + " | ".join(cfg.tasks) + " | mean success % | mean route % |"
    lines = [f"# Checkpoint selection: {cfg.agent}, {cfg.episodes_per_task} episodes per task, seed {cfg.seed}", "",
             head, "|---" * (len(cfg.tasks) + 3) + "|"]
    for name, (s, r) in sorted(scores.items(), key=lambda kv: kv[1], reverse=True):
        cells = " | ".join(f"{100 * results[name][t]['success_rate']:.1f}" for t in cfg.tasks)
        mark = " (chosen)" if name == best else ""
        lines.append(f"| {name}{mark} | {cells} | {100 * s:.1f} | {100 * r:.1f} |")
    lines += [""] + render_paired(pairs or {}, next(iter(cfg.candidates)))
    lines += ["Checkpoints: " + ", ".join(f"{n} = {portable(p)}" for n, p in cfg.candidates.items()), ""]
    return "\n".join(lines)


def select(cfg: SelectConfig) -> str:
    """Run every candidate; write the selection; return the chosen candidate's name."""
    from vtg_gym.benchmark.runner import BenchmarkConfig, run_benchmark

    runs = Path(cfg.runs)
    extra = json_object(cfg.agent_kwargs, "--agent-kwargs")
    results, scores = {}, {}
    for name, path in cfg.candidates.items():
        print(f"== {name}: {path}", flush=True)
        bench = BenchmarkConfig(agent=cfg.agent, agent_kwargs={**extra, "checkpoint": path}, tasks=tuple(cfg.tasks),
                                episodes_per_task=cfg.episodes_per_task, seed=cfg.seed)
        results[name] = run_benchmark(runs / name, bench, workers=cfg.workers, progress=not cfg.quiet)["results"]
        scores[name] = score(results[name], cfg.tasks)
    best = max(scores, key=lambda n: scores[n])
    reference, *others = cfg.candidates
    outcomes = {name: episode_successes(runs / name) for name in cfg.candidates}
    pairs = {name: paired(outcomes[reference], outcomes[name]) for name in others}
    text = render(scores, results, cfg, best, pairs)
    print(text)
    (runs / "selection.md").write_text(text)
    doc = {"chosen": best, "checkpoint": portable(cfg.candidates[best]), "seed": cfg.seed, "tasks": list(cfg.tasks),
           "episodes_per_task": cfg.episodes_per_task,
           "scores": {n: {"success": s, "route_completion": r} for n, (s, r) in scores.items()},
           "paired_against": reference, "paired": pairs}
    (runs / "selection.json").write_text(json.dumps(doc, indent=1) + "\n")
    if cfg.copy_best:
        Path(cfg.copy_best).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(cfg.candidates[best], cfg.copy_best)
        print(f"copied {cfg.candidates[best]} -> {cfg.copy_best}")
    return best


def main(argv: list[str] | None = None) -> int:
    from agents.dataclass_cli import parse
    from vtg_gym.benchmark.runner import BenchmarkError

    cfg = parse(SelectConfig, argv, prog="python -m experiments.select_checkpoint")
    try:
        select(cfg)
    except BenchmarkError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
