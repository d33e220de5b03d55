"""Paper Table IV: the AddNoise benchmark for several agents, in the paper's layout, beside the paper's rows.

    python -m experiments.table4 --agents expert vtgnet cilrs_pp cilrs --episodes-per-task 60 --workers 2

Each agent runs the full grid (6 tasks) with ``python -m vtg_gym.benchmark`` into ``RUNS/<agent>``
(resumable: a rerun skips finished episodes), then ``OUT/<agent>/results.json`` and ``episodes.csv``
are copied next to ``OUT/table4.md``: success % per task with 95% Wilson intervals, route completion
and outcomes by class, the paper's rows (CARLA) for reference, and our VTGNet against the paper's row
column by column. Learned agents use the released checkpoints unless ``--checkpoint NAME=PATH``.
``OUT/<agent>/run.json`` records the benchmark's settings and the arguments the agent was built with,
its defaults included (``vtg_gym.agent.agent_arguments``), since a default may change later.
Where ``OUT`` already holds a row of the agent (the committed one, say), the new row is first paired
with it episode by episode and the comparison printed (``experiments.compare_runs``): is it better, or
only other episodes' luck?
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

from experiments.compare_runs import compare, episode_rows
from experiments.compare_runs import render as render_comparison
from experiments.kept_rows import kept_rows, table_order
from experiments.paths import portable
from vtg_gym.agent import agent_arguments, agent_spec, check_buildable
from vtg_gym.benchmark.metrics import format_table
from vtg_gym.benchmark.runner import BenchmarkConfig, BenchmarkError, run_benchmark
from vtg_gym.benchmark.paper import COLUMNS, PAPER_TABLE4, column_title, grid_markdown
from vtg_gym.benchmark.tasks import TASKS
from vtg_gym.strict import positive_int


def render(results: dict[str, dict], walls: dict[str, float | None], episodes: int) -> str:
    head = "| agent | " + " | ".join(column_title(t) for t in COLUMNS) + " |"
    rule = "|---" * (len(COLUMNS) + 1) + "|"
    lines = [f"# Table IV: AddNoise benchmark, success % [95% CI], {episodes} episodes per task", "",
             *grid_markdown(results)]
    if "vtgnet" in results:
        lines += ["", "## VTGNet against the paper's row (percentage points)", "", head.replace("agent", "row"), rule]
        ours = [results["vtgnet"].get(t) for t in COLUMNS]
        lines.append("| ours - paper | " + " | ".join(
            "-" if r is None else f"{100 * r['success_rate'] - p:+.1f}" for r, p in zip(ours, PAPER_TABLE4["VTGNet"]))
            + " |")
    lines += ["", "## Route completion and outcomes", "",
              "| agent | task | success % | route % | static | vehicle | pedestrian | timeout | off route |",
              "|---|---|---|---|---|---|---|---|---|"]
    for agent, res in results.items():
        for t in COLUMNS:
            r = res.get(t)
            if r is None:
                continue
            c = r["collisions"]
            lines.append(f"| {agent} | {t} | {100 * r['success_rate']:.1f} | {100 * r['route_completion']:.1f} | "
                         f"{c['static']} | {c['vehicle']} | {c['pedestrian']} | {r['timeouts']} | "
                         f"{r.get('off_route', 0)} |")
    lines += ["", "Wall time of each agent's grid run (summed over the invocations that ran its episodes, resumed "
              "ones included; kept: a row kept from an earlier run by --keep): "
              + ", ".join(f"{a} kept" if w is None else f"{a} {w / 60:.1f} min" for a, w in walls.items()), ""]
    return "\n".join(lines)


#: File in a row's run directory that sums the wall time [s] of every invocation that ran episodes.
WALL_FILE = "wall_s_total.txt"


def add_wall_time(run_dir: Path, wall_s: float) -> float:
    """Add ``wall_s`` to the run directory's total (resumed invocations included) and return the total [s]."""
    path = run_dir / WALL_FILE
    total = (float(path.read_text()) if path.exists() else 0.0) + wall_s
    path.write_text(f"{total:.1f}\n")
    return total


def against_previous(previous: Path, run_dir: Path, label: str) -> str:
    """The new row paired, episode by episode, with the row of ``label`` it replaces in OUT
    (``experiments.compare_runs``); a line saying why not where there is none or it drove other episodes."""
    if not (previous / "episodes.csv").is_file():
        return f"{label}: no earlier row in {previous.parent} to compare with"
    try:
        table = compare(episode_rows(previous), episode_rows(run_dir), label)
    except ValueError as e:
        return f"{label}: not compared with the row it replaces ({e})"
    return render_comparison(f"{label} before", f"{label} now", table)


def run_row(label: str, cfg: BenchmarkConfig, runs: str | Path, out: Path, workers: int,
            progress: bool) -> tuple[dict, float, float]:
    """Run (or resume) one row's grid into ``RUNS/label``, copy its results.json and episodes.csv to
    ``OUT/label`` and print its table; returns the results, this invocation's wall time [s] (0 when
    every episode was already done) and the run's total over all invocations. Ctrl-C propagates: a
    rerun continues."""
    run_dir = Path(runs) / label
    t0 = time.perf_counter()
    run = run_benchmark(run_dir, cfg, workers=workers, progress=progress)
    wall = time.perf_counter() - t0 if run["episodes_run"] else 0.0
    total = add_wall_time(run_dir, wall)
    print(against_previous(out / label, run_dir, label))
    (out / label).mkdir(parents=True, exist_ok=True)
    for name in ("results.json", "episodes.csv"):
        shutil.copyfile(run_dir / name, out / label / name)
    print(format_table(label, run["results"]))
    return run["results"], wall, total


def parse_checkpoints(items: list[str], agents: list[str]) -> dict[str, str]:
    """``--checkpoint NAME=PATH`` items as {NAME: PATH}; each NAME must be one of ``agents``."""
    out = {}
    for item in items:
        name, sep, path = item.partition("=")
        if not sep or not name or not path:
            raise ValueError(f"--checkpoint takes NAME=PATH, got {item!r}")
        if name not in agents:
            raise ValueError(f"--checkpoint {item!r}: {name!r} is not one of --agents {agents}")
        out[name] = path
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m experiments.table4", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--agents", nargs="+", default=["expert", "vtgnet", "cilrs_pp", "cilrs"],
                   help="registered agent names (in table order)")
    p.add_argument("--episodes-per-task", type=positive_int, default=60, help="episodes per task (the paper: 60)")
    p.add_argument("--workers", type=positive_int, default=2, help="benchmark worker processes")
    p.add_argument("--seed", type=int, default=0, help="benchmark seed: the same routes for every agent")
    p.add_argument("--checkpoint", action="append", default=[], metavar="NAME=PATH",
                   help="a checkpoint for agent NAME instead of its released one (repeatable)")
    p.add_argument("--runs", default="runs/table4", help="benchmark run directories (one per agent)")
    p.add_argument("--out", default="experiments/results/table4", help="where table4.md and the results go")
    p.add_argument("--keep", action="store_true",
                   help="keep the rows already in OUT's table4.md that are not run again, from their committed "
                        "results.json and run.json (rows whose checkpoints this machine lacks), in the table's order")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    args = p.parse_args(argv)
    out = Path(args.out)
    try:
        checkpoints = parse_checkpoints(args.checkpoint, args.agents)
        if out.exists() and not out.is_dir():
            raise ValueError(f"--out {out} is a file, not a directory")
        for agent in args.agents:  # every row's agent, before the first row's grid runs
            agent_spec(agent)
            check_buildable(agent, {"checkpoint": checkpoints[agent]} if agent in checkpoints else {})
        kept = kept_rows(out, "table4.md", args.agents, args.episodes_per_task) if args.keep else []
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    results: dict[str, dict] = {}
    walls: dict[str, float | None] = {}
    for label in kept:
        results[label] = json.loads((out / label / "results.json").read_text())
        walls[label] = None
    for agent in args.agents:
        kwargs = {"checkpoint": checkpoints[agent]} if agent in checkpoints else {}
        cfg = BenchmarkConfig(agent=agent, agent_kwargs=kwargs, tasks=tuple(TASKS),
                              episodes_per_task=args.episodes_per_task, seed=args.seed)
        try:
            results[agent], wall, walls[agent] = run_row(agent, cfg, args.runs, out, args.workers, not args.quiet)
        except KeyboardInterrupt:
            print("interrupted: rerun the same command to continue", file=sys.stderr)
            return 130
        except BenchmarkError as e:
            print(f"error: {agent}: {e}", file=sys.stderr)
            return 2
        doc = cfg.to_json()
        arguments = agent_arguments(agent, kwargs)  # the defaults it drove with, which may change later
        for record in (doc["agent_kwargs"], arguments):  # no machine paths in the results
            if record.get("checkpoint"):
                record["checkpoint"] = portable(record["checkpoint"])
        (out / agent / "run.json").write_text(json.dumps(
            {"benchmark": doc, "agent_arguments": arguments, "wall_s_this_invocation": round(wall, 1),
             "wall_s_total": round(walls[agent], 1)}, indent=2, default=repr))
    order = table_order(out, "table4.md", list(results)) if args.keep else list(results)
    results = {label: results[label] for label in order}
    text = render(results, {label: walls[label] for label in order}, args.episodes_per_task)
    (out / "table4.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
