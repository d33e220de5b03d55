"""The expert's AddNoise benchmark: the full grid (6 tasks x 60 episodes) with its wall time.

    python experiments/expert_benchmark.py [--workers 2] [--episodes-per-task 60] [--out runs/benchmark/expert]

A thin wrapper around ``python -m vtg_gym.benchmark --agent expert`` that also records the wall time
in ``OUT/wall_time.json``. Goals: the expert succeeds in >= 98% of the episodes of every task, and the
360 episodes take <= 30 minutes on 2 cores (the expert runs with camera_enabled=False).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from vtg_gym.benchmark.runner import BenchmarkConfig, run_benchmark
from vtg_gym.benchmark.tasks import TASKS


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--episodes-per-task", type=int, default=60)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="runs/benchmark/expert")
    args = p.parse_args(argv)
    cfg = BenchmarkConfig(agent="expert", tasks=tuple(TASKS), episodes_per_task=args.episodes_per_task, seed=args.seed)
    t0 = time.perf_counter()
    run = run_benchmark(args.out, cfg, workers=args.workers)
    wall = time.perf_counter() - t0
    doc = {"wall_s": round(wall, 1), "episodes_run": run["episodes_run"], "workers": args.workers,
           "min_success_rate": min(r["success_rate"] for r in run["results"].values())}
    Path(args.out, "wall_time.json").write_text(json.dumps(doc, indent=2))
    print(json.dumps(doc))
    return 0 if doc["min_success_rate"] >= 0.98 else 1


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
