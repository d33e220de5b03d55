"""RL and imitation baselines in the Table IV layout, with what each cost to train, and their learning curves.

    python -m experiments.rl_table --row ppo_state=runs/ppo_state/model.zip \\
        --row dagger_state=runs/dagger_state/policy.pt --row bc_state=runs/bc_state/policy.pt \\
        --episodes-per-task 20 --workers 2 --out experiments/results/rl

Each ``--row LABEL=PATH`` is a saved SB3 model or SB3/imitation policy (``--agent sb3``); it runs the
whole grid with ``python -m vtg_gym.benchmark`` into ``RUNS/LABEL`` (resumable) on the same routes as
every other agent (``--seed``). ``OUT/table.md`` has the success % [95% CI] per task beside the paper's
rows, route completion and outcomes, and each row's training cost read from the run directory the
model sits in: env steps, wall time and steps/s (``agents.rl.train_sb3``: its TensorBoard log;
``agents.rl.train_imitation``: its ``result.json``). ``OUT/learning_curves.png`` plots the RL rows'
mean episode return against env steps. ``OUT/LABEL/`` gets the benchmark's results.json and episodes.csv.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from experiments.kept_rows import kept_rows
from experiments.paths import portable
from experiments.table4 import render, run_row
from vtg_gym.benchmark.runner import BenchmarkConfig
from vtg_gym.benchmark.tasks import TASKS


def parse_rows(items: list[str]) -> dict[str, Path]:
    rows: dict[str, Path] = {}
    for item in items:
        label, sep, path = item.partition("=")
        if not sep or not label or not path:
            raise ValueError(f"--row takes LABEL=PATH, got {item!r}")
        if label in rows:
            raise ValueError(f"--row {label!r} given twice")
        if not Path(path).expanduser().is_file():
            raise ValueError(f"--row {label}: no file {path!r}")
        rows[label] = Path(path).expanduser()
    if not rows:
        raise ValueError("give at least one --row LABEL=PATH")
    return rows


def _event_scalars(path: Path, tag: str) -> list[tuple[int, float, float]]:
    """(step, wall time [s], value) of a TensorBoard scalar in one event file."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(path), size_guidance={"scalars": 0})
    acc.Reload()
    return [(e.step, e.wall_time, e.value) for e in acc.Scalars(tag)] if tag in acc.Tags().get("scalars", []) else []


def _tb_scalars(run_dir: Path, tag: str) -> list[tuple[int, float, float]]:
    """The scalar over every event file under ``run_dir`` (a resumed run writes several), by step."""
    return sorted(p for f in sorted(run_dir.rglob("events.out.tfevents.*")) for p in _event_scalars(f, tag))


def _observation_note(observation: str, camera: dict) -> str:
    """``", camera 44x100 observation"`` for a run that saw the camera; nothing for ``state`` (most rows)."""
    if observation == "state":
        return ""
    size = f" {camera['height']}x{camera['width']}" if camera.get("height") and camera.get("width") else ""
    return f", {observation}{size} observation"


def training_cost(model_path: Path) -> dict:
    """Env steps, wall time and steps/s of the run that made ``model_path`` (see the module docstring)."""
    run = model_path.parent
    result = run / "result.json"
    if result.exists():  # agents.rl.train_imitation
        r = json.loads(result.read_text())
        steps = int(r["expert_labels"])
        trainer = f"imitation {r['method']}" + (f" on {r['task']}" if "task" in r else "")
        trainer += ", steer/accel action" if r.get("action") == "accel" else ""
        options = r.get("env_options", {})
        trainer += _observation_note(options.get("observation", "state"), options.get("camera", {}))
        return {"trainer": trainer, "env_steps": steps, "expert_labels": steps,
                "wall_s": float(r["wall_s"]), "steps_per_s": steps / max(float(r["wall_s"]), 1e-9)}
    fps = _tb_scalars(run, "time/fps")
    if fps:  # agents.rl.train_sb3 (a resumed run has several event files: wall time is their sum)
        config = json.loads((run / "config.json").read_text()) if (run / "config.json").exists() else {}
        wall = 0.0
        for f in sorted(run.rglob("events.out.tfevents.*")):  # one per (re)start; its name holds its start time
            pts = _event_scalars(f, "time/fps")
            if pts:
                wall += pts[-1][1] - float(f.name.split(".")[3])
        steps = fps[-1][0]
        trainer = f"sb3 {config.get('algo', '?')} on {config.get('task', '?')}"
        trainer += ", steer/accel action" if config.get("action") == "accel" else ""
        trainer += _observation_note(config.get("observation", "state"),
                                     {"height": config.get("camera_height"), "width": config.get("camera_width")})
        if config.get("init_from"):
            trainer += f", started from {Path(config['init_from']).parent.name}/{Path(config['init_from']).name}"
        return {"trainer": trainer, "env_steps": steps,
                "expert_labels": 0, "wall_s": wall, "steps_per_s": steps / max(wall, 1e-9)}
    return {"trainer": "unknown (no result.json or TensorBoard log beside the model)"}


def cost_table(costs: dict[str, dict]) -> str:
    lines = ["## Training cost (measured on this machine, from each run's own log)", "",
             "| row | trained by | env steps | expert labels | wall time [min] | env steps/s |", "|---|---|---|---|---|---|"]
    for label, c in costs.items():
        if "env_steps" not in c:
            lines.append(f"| {label} | {c['trainer']} | - | - | - | - |")
            continue
        lines.append(f"| {label} | {c['trainer']} | {c['env_steps']:,} | {c['expert_labels']:,} | "
                     f"{c['wall_s'] / 60:.1f} | {c['steps_per_s']:.0f} |")
    return "\n".join(lines) + "\n"


def plot_curves(rows: dict[str, Path], path: Path) -> bool:
    """Mean episode return against env steps of every row with an SB3 TensorBoard log; False if none."""
    curves = {label: _tb_scalars(p.parent, "rollout/ep_rew_mean") for label, p in rows.items()}
    curves = {k: v for k, v in curves.items() if v}
    if not curves:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    for label, pts in curves.items():
        ax.plot([p[0] for p in pts], [p[2] for p in pts], label=label)
    ax.set_xlabel("env steps")
    ax.set_ylabel("mean episode return")
    ax.set_title("Learning curves (training envs, AddNoise every 5 s)")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return True


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m experiments.rl_table", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--row", action="append", default=[], metavar="LABEL=PATH",
                   help="a saved SB3 model or SB3/imitation policy, as row LABEL (repeatable, in table order)")
    p.add_argument("--episodes-per-task", type=int, default=60, help="episodes per task (the paper: 60)")
    p.add_argument("--tasks", nargs="+", default=list(TASKS), choices=list(TASKS), help="tasks (default: the grid)")
    p.add_argument("--workers", type=int, default=2, help="benchmark worker processes")
    p.add_argument("--seed", type=int, default=0, help="benchmark seed: the same routes for every agent")
    p.add_argument("--runs", default="runs/rl_table", help="benchmark run directories (one per row)")
    p.add_argument("--out", default="experiments/results/rl", help="where table.md, the curves and the results go")
    p.add_argument("--keep", action="store_true",
                   help="keep the rows already in OUT's table that are not given again, from their committed "
                        "results.json and run.json (earlier rows whose models this machine lacks), before the new ones")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    args = p.parse_args(argv)
    out = Path(args.out)
    try:
        rows = parse_rows(args.row)
        if args.episodes_per_task < 1:
            raise ValueError(f"--episodes-per-task must be >= 1, got {args.episodes_per_task}")
        kept = kept_rows(out, "table.md", rows, args.episodes_per_task) if args.keep else []
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    results, walls, costs = {}, {}, {}
    for label in kept:
        results[label] = json.loads((out / label / "results.json").read_text())
        walls[label] = None
        costs[label] = json.loads((out / label / "run.json").read_text()).get("training_cost", {"trainer": "?"})
    for label, path in rows.items():
        cfg = BenchmarkConfig(agent="sb3", agent_kwargs={"path": str(path)}, tasks=tuple(args.tasks),
                              episodes_per_task=args.episodes_per_task, seed=args.seed)
        try:
            results[label], wall, walls[label] = run_row(label, cfg, args.runs, out, args.workers, not args.quiet)
        except KeyboardInterrupt:
            print("interrupted: rerun the same command to continue", file=sys.stderr)
            return 130
        costs[label] = training_cost(path)
        (out / label / "run.json").write_text(json.dumps(
            {"model": portable(path), "episodes_per_task": args.episodes_per_task, "seed": args.seed,
             "training_cost": costs[label], "wall_s_this_invocation": round(wall, 1),
             "wall_s_total": round(walls[label], 1)}, indent=2))
    text = render(results, walls, args.episodes_per_task) + "\n" + cost_table(costs)
    if plot_curves(rows, out / "learning_curves.png") or (kept and (out / "learning_curves.png").exists()):
        text += "\n![learning curves](learning_curves.png)\n"
    out.mkdir(parents=True, exist_ok=True)
    (out / "table.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
