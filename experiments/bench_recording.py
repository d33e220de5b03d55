"""The cost of ``--record all``: the same benchmark episodes without and with recording, one after the
other in this process, their wall-time ratio, and a check that the results are the same.

    python -m experiments.bench_recording [--agent expert] [--tasks TrainingConditions-Dynamic] [--episodes 2]
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

from vtg_gym.jobs.recording import RecordConfig
from vtg_gym.benchmark.runner import BenchmarkConfig, run_benchmark


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--agent", default="expert", help="benchmark agent")
    p.add_argument("--tasks", nargs="+", default=["TrainingConditions-Dynamic"], help="benchmark tasks")
    p.add_argument("--episodes", type=int, default=2, help="episodes per task")
    args = p.parse_args(argv)
    root = Path(tempfile.mkdtemp(prefix="bench_recording_"))
    cfg = BenchmarkConfig(agent=args.agent, tasks=tuple(args.tasks), episodes_per_task=args.episodes)
    walls, results = {}, {}
    for mode in ("none", "all"):
        t0 = time.perf_counter()
        results[mode] = run_benchmark(root / mode, cfg, progress=False, record=RecordConfig(mode))["results"]
        walls[mode] = time.perf_counter() - t0
        print(f"--record {mode}: {walls[mode]:.1f} s")
    videos = sorted((root / "all").rglob("*.mp4"))
    size_mb = sum(v.stat().st_size for v in videos) / 1e6
    same = results["none"] == results["all"]
    print(f"--record all vs none: {walls['all'] / walls['none']:.2f}x the wall time; {len(videos)} videos, "
          f"{size_mb:.1f} MB; results identical: {same}")
    print(json.dumps({"wall_s": {k: round(v, 1) for k, v in walls.items()}, "ratio": round(walls["all"] / walls["none"], 3),
                      "videos": len(videos), "video_mb": round(size_mb, 2), "identical": same}))
    shutil.rmtree(root, ignore_errors=True)
    return 0 if same else 1


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
