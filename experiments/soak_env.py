"""Soak test: many resets and steps in one process must not grow memory.

    python experiments/soak_env.py                    # 200 resets, 10,000 steps (issue 2's check)
    python experiments/soak_env.py --resets 20 --steps 1000 --traffic dynamic

Prints the resident set size after warm-up and at the end, and the growth (goal: < 50 MB).
Episodes are cut to ``steps / resets`` steps so that every reset is exercised.
"""

from __future__ import annotations

import argparse
import os
import resource
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import vtg_gym  # noqa: E402,F401


def rss_mb() -> float:
    """Current resident set size in MB (Linux /proc; falls back to the peak from getrusage)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--resets", type=int, default=200)
    ap.add_argument("--steps", type=int, default=10_000)
    ap.add_argument("--traffic", default="empty")
    ap.add_argument("--town", default="Town01")
    args = ap.parse_args()
    env = gym.make("vtg_gym/Drive-v0", town=args.town, traffic=args.traffic, weather="all")
    rng = np.random.default_rng(0)
    per_episode = max(1, args.steps // args.resets)
    env.reset(seed=0)
    for _ in range(50):  # warm-up: caches, first allocations
        env.step(np.array([0.0, 0.5, 0.0], np.float32))
    start = rss_mb()
    t0 = time.perf_counter()
    steps = resets = 0
    while resets < args.resets or steps < args.steps:
        resets += 1
        env.reset(seed=resets)
        for _ in range(per_episode):
            _, _, term, trunc, _ = env.step(np.array([rng.normal(0, 0.1), 0.5, 0.0], np.float32).clip(-1, 1))
            steps += 1
            if term or trunc:
                break
        if resets % 50 == 0:
            print(f"  {resets} resets, {steps} steps, rss {rss_mb():.1f} MB")
    end = rss_mb()
    env.close()
    print(f"{resets} resets, {steps} steps in {time.perf_counter() - t0:.0f} s: "
          f"rss {start:.1f} MB -> {end:.1f} MB, growth {end - start:+.1f} MB (goal < 50 MB)")


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
