"""Collector throughput: frames/s with --workers 1 and --workers 2, and their ratio.

    python experiments/bench_collect.py [--episodes-per-weather 2] [--traffic dynamic] [--out DIR]

Both runs collect the same plan (same seed) into fresh directories, in the same session, one after
the other; the ratio is frames/s(workers 2) / frames/s(workers 1). Goal on a 2-core machine: >= 1.7.
It also prints the CPU seconds each run used and the average number of busy cores: if another program
holds a core, ``cores_used`` of the 2-worker run stays near 1 and the ratio says nothing about the code.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import tempfile
from pathlib import Path

from vtg_gym.collect.cli import config_from_args, build_parser
from vtg_gym.collect.run import collect


def _cpu_s() -> float:
    """User + system CPU seconds of this process and its finished children (the workers)."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--episodes-per-weather", type=int, default=2)
    p.add_argument("--traffic", default="dynamic")
    p.add_argument("--weathers", default="all")
    p.add_argument("--route-length", type=float, nargs=2, default=(200.0, 500.0))
    p.add_argument("--out", default=None, help="keep the two datasets here (default: a temporary directory)")
    args = p.parse_args(argv)
    root = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="bench_collect_"))
    cfg = config_from_args(build_parser().parse_args([
        "--traffic", args.traffic, "--weathers", args.weathers, "--episodes-per-weather", str(args.episodes_per_weather),
        "--route-length", *map(str, args.route_length)]))
    rates = {}
    for workers in (1, 2):
        out = root / f"workers{workers}"
        shutil.rmtree(out, ignore_errors=True)
        cpu0 = _cpu_s()
        load0 = os.getloadavg()[0]
        r = collect(out, cfg, workers=workers, progress=False)
        cpu = _cpu_s() - cpu0
        rates[workers] = {"frames": r.frames_run, "wall_s": round(r.wall_s, 2), "frames_per_s": round(r.frames_per_s, 2),
                          "cpu_s": round(cpu, 1), "cores_used": round(cpu / r.wall_s, 2),
                          "loadavg_1min_before": round(load0, 2)}
        print(f"workers={workers}: {r.frames_run} frames in {r.wall_s:.1f} s = {r.frames_per_s:.1f} frames/s "
              f"({cpu:.0f} CPU s: {cpu / r.wall_s:.2f} cores busy on average)")
    ratio = rates[2]["frames_per_s"] / rates[1]["frames_per_s"]
    print(json.dumps({"rates": rates, "speedup_2_over_1": round(ratio, 3), "goal": 1.7}))
    if not args.out:
        shutil.rmtree(root, ignore_errors=True)
    return 0 if ratio >= 1.7 else 1


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
