"""Env speed with dynamic traffic against empty traffic, measured in one process.

The ego is driven by the demo driver of ``vtg_gym.tools.traffic_video`` (route following that slows for
what is ahead, so that episodes do not end in a crash at once); only the time inside ``env.step``
is counted (CPU time of this process, which other load on the machine disturbs less than wall
time), for both kinds. Empty and dynamic runs alternate for ``--rounds`` rounds and the best
round of each is kept (the least disturbed by the machine), so the ratio compares like with like.

    python experiments/bench_traffic.py                       # Town01 and Town02, density 0.5 and 1.0
    python experiments/bench_traffic.py --towns Town01 --densities 0.5 --steps 300 --rounds 2
    python experiments/bench_traffic.py --crossings 4 --densities 0.5   # also: how often people step
                                                                         # out in front of the ego

Prints steps/s per configuration and the ratio empty / dynamic (goal: <= 1.5). With ``--crossings M``
it also drives M minutes per town and density (camera off) and prints how many pedestrians stepped
out in front of the ego per minute of driving (ego faster than 2 m/s), and how many of those the
demo driver stopped for.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import math  # noqa: E402

import gymnasium as gym  # noqa: E402

import vtg_gym  # noqa: E402,F401
from vtg_gym.traffic.pedestrians import Mode  # noqa: E402
from vtg_gym.tools.traffic_video import demo_action  # noqa: E402


def steps_per_s(env, steps: int, seed: int) -> float:
    """Control steps per second of env.step alone (the driver's time is not counted)."""
    env.reset(seed=seed)
    base = env.unwrapped
    spent = 0.0
    episode = seed
    for _ in range(steps):
        action = demo_action(base.privileged())
        t0 = time.process_time()
        _, _, term, trunc, _ = env.step(action)
        spent += time.process_time() - t0
        if term or trunc:
            episode += 1000
            env.reset(seed=episode)
    return steps / spent


def crossing_rate(town: str, density: float, minutes: float, seed: int) -> tuple[float, int, int]:
    """(minutes of driving, pedestrians who stepped out ahead of the ego, of which it stopped for)."""
    env = gym.make("vtg_gym/Drive-v0", town=town, traffic="dynamic", traffic_density=density, camera_enabled=False,
                   route_length_m=(300.0, 600.0))
    try:
        base = env.unwrapped
        crowd = base.world.traffic.crowd
        env.reset(seed=seed)
        episode, driving, seen = seed, 0, {}
        for _ in range(int(minutes * 60 * base.config.control_hz)):
            _, _, term, trunc, _ = env.step(demo_action(base.privileged()))
            ego = base.world.ego_state()
            driving += ego.speed > 2.0
            for i, trip in crowd.trips.items():
                if trip.targeted and crowd.mode[i] == Mode.CROSS and (episode, i) not in seen:
                    ahead = float((trip.crossing.points[1] - ego.position[:2]) @ [math.cos(ego.yaw), math.sin(ego.yaw)])
                    if ahead > 0:
                        seen[(episode, i)] = False
            for key in seen:
                if key[0] == episode and ego.speed < 0.5:
                    seen[key] = True
            if term or trunc:
                episode += 1
                env.reset(seed=episode)
        return driving / base.config.control_hz / 60.0, len(seen), sum(seen.values())
    finally:
        env.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--towns", nargs="+", default=["Town01", "Town02"])
    ap.add_argument("--densities", nargs="+", type=float, default=[0.5, 1.0])
    ap.add_argument("--steps", type=int, default=400, help="control steps per measurement")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--crossings", type=float, default=0.0, metavar="MINUTES",
                    help="also measure the rate of crossings in front of the ego over this many minutes")
    args = ap.parse_args()
    for town in args.towns:
        empty = gym.make("vtg_gym/Drive-v0", town=town, traffic="empty")
        dynamic = {d: gym.make("vtg_gym/Drive-v0", town=town, traffic="dynamic", traffic_density=d)
                   for d in args.densities}
        try:
            best = {"empty": 0.0, **{d: 0.0 for d in args.densities}}
            for _ in range(args.rounds):
                best["empty"] = max(best["empty"], steps_per_s(empty, args.steps, args.seed))
                for d, env in dynamic.items():
                    best[d] = max(best[d], steps_per_s(env, args.steps, args.seed))
            print(f"{town}: empty {best['empty']:6.1f} steps/s")
            for d in args.densities:
                t = dynamic[d].unwrapped.world.traffic
                print(f"{town}: dynamic density {d:.2f} ({t.n_vehicles} vehicles, {t.n_pedestrians} pedestrians) "
                      f"{best[d]:6.1f} steps/s   empty/dynamic = {best['empty'] / best[d]:.2f}x")
        finally:
            empty.close()
            for env in dynamic.values():
                env.close()
        for d in args.densities if args.crossings > 0 else []:
            minutes, n, stopped = crossing_rate(town, d, args.crossings, args.seed + 1)
            print(f"{town}: density {d:.2f}: {n} pedestrians stepped out in front of the ego in {minutes:.1f} min "
                  f"of driving ({n / max(minutes, 1e-9):.2f}/min); the demo driver stopped for {stopped}")


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
