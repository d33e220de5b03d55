"""What the expert pays for reading its inputs from ``info`` instead of the env object.

    python -m experiments.bench_privileged_info [--episodes 3] [--traffic dynamic] [--rounds 2] [--route-length MIN MAX]

The benchmark and the collector hand agents an ``EpisodeDescription``, never the env, so the expert
reads the route, its state and the other road users from ``info["privileged"]`` (``privileged_info=True``:
the env encodes them as arrays every step, the expert decodes them). This drives the same seeded
episodes both ways in one process, alternating the two so that both see the same machine load,
checks that every action is bit-identical, and prints each way's env steps/s and
``info / env steps/s: <r>x``. No camera: the expert does not render, so the encoding is the whole
difference.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import vtg_gym  # noqa: F401  (registers the envs)
from vtg_gym.agent import EpisodeDescription
from vtg_gym.expert import ExpertAgent


def drive(seed: int, traffic: str, through_info: bool, route_length_m: tuple[float, float] | None = None
          ) -> tuple[np.ndarray, float]:
    """The expert's actions on episode ``seed`` and the seconds its steps took (env step + expert act)."""
    extra = {"route_length_m": tuple(route_length_m)} if route_length_m else {}
    env = gym.make("vtg_gym/Drive-v0", traffic=traffic, camera_enabled=False, privileged_info=through_info, **extra)
    expert = ExpertAgent()
    obs, info = env.reset(seed=seed)
    expert.reset(EpisodeDescription.of(env) if through_info else env)
    actions, t0 = [], time.perf_counter()
    while True:
        actions.append(expert.act(obs, info))
        obs, _, terminated, truncated, info = env.step(actions[-1])
        if terminated or truncated:
            break
    seconds = time.perf_counter() - t0
    env.close()
    return np.stack(actions), seconds


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=3, help="seeded episodes (seeds 0..N-1)")
    ap.add_argument("--traffic", default="dynamic", choices=["empty", "dynamic"], help="traffic of the episodes")
    ap.add_argument("--rounds", type=int, default=2, help="times each episode is driven each way")
    ap.add_argument("--route-length", type=float, nargs=2, metavar=("MIN", "MAX"), default=None,
                    help="route length range [m] (default: the env's)")
    args = ap.parse_args()
    steps = {"env": 0, "info": 0}
    seconds = {"env": 0.0, "info": 0.0}
    for _ in range(args.rounds):
        for seed in range(args.episodes):
            by_env, t_env = drive(seed, args.traffic, False, args.route_length)
            by_info, t_info = drive(seed, args.traffic, True, args.route_length)
            if not np.array_equal(by_env, by_info):
                raise SystemExit(f"episode {seed}: the expert acts differently through info")
            steps["env"] += len(by_env)
            steps["info"] += len(by_info)
            seconds["env"] += t_env
            seconds["info"] += t_info
    rate = {k: steps[k] / seconds[k] for k in steps}
    print(f"{args.episodes} episodes x {args.rounds} rounds, {args.traffic} traffic, {steps['env']} steps each way, "
          "actions identical")
    print(f"expert reading the env:  {rate['env']:.1f} steps/s")
    print(f"expert reading info:     {rate['info']:.1f} steps/s")
    print(f"info / env steps/s: {rate['info'] / rate['env']:.3f}x")
    return 0


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
