"""The Ray backend's overhead: the same collection plan with --workers 2 on the local pool and on a
local Ray, one after the other in this process, and their frames/s ratio (ray / local).

    python -m experiments.bench_ray [--episodes-per-weather 1] [--traffic empty] [--out DIR]

Ray is started before its run is timed, as a cluster would be already running; its start-up time is
printed on its own. The two datasets must be byte-identical (checked). Goal: ratio >= 0.9.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

from vtg_gym.collect.cli import build_parser, config_from_args
from vtg_gym.collect.run import collect
from vtg_gym.jobs.backend import Backend


def _same_files(a: Path, b: Path) -> bool:
    files = sorted(p.relative_to(a) for p in (a / "episodes").rglob("*") if p.is_file())
    return files == sorted(p.relative_to(b) for p in (b / "episodes").rglob("*") if p.is_file()) and all(
        (a / f).read_bytes() == (b / f).read_bytes() for f in files)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--episodes-per-weather", type=int, default=1, help="episodes per weather (five weathers)")
    p.add_argument("--traffic", default="empty", help="traffic kind of the plan")
    p.add_argument("--route-length", type=float, nargs=2, default=(200.0, 300.0), help="route length range [m]")
    p.add_argument("--out", default=None, help="keep the two datasets here (default: a temporary directory)")
    args = p.parse_args(argv)
    import ray

    from vtg_gym.jobs.ray_pool import init_ray

    root = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="bench_ray_"))
    cfg = config_from_args(build_parser().parse_args([
        "--traffic", args.traffic, "--episodes-per-weather", str(args.episodes_per_weather),
        "--route-length", *map(str, args.route_length)]))
    rates = {}
    for name in ("local", "ray"):
        out = root / name
        shutil.rmtree(out, ignore_errors=True)
        if name == "ray":
            t0 = time.perf_counter()
            init_ray(num_cpus=2)
            print(f"ray start-up: {time.perf_counter() - t0:.1f} s (not counted)")
        r = collect(out, cfg, workers=2, progress=False, backend=Backend(name))
        rates[name] = {"frames": r.frames_run, "wall_s": round(r.wall_s, 2), "frames_per_s": round(r.frames_per_s, 2)}
        print(f"{name}: {r.frames_run} frames in {r.wall_s:.1f} s = {r.frames_per_s:.1f} frames/s")
    ray.shutdown()
    same = _same_files(root / "local", root / "ray")
    ratio = rates["ray"]["frames_per_s"] / rates["local"]["frames_per_s"]
    print(f"ray vs local (2 workers each): {ratio:.2f}x; datasets byte-identical: {same}")
    print(json.dumps({"rates": rates, "ratio_ray_over_local": round(ratio, 3), "identical": same, "goal": 0.9}))
    if not args.out:
        shutil.rmtree(root, ignore_errors=True)
    return 0 if same and ratio >= 0.9 else 1


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
