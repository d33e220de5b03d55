"""RL env speed, as ratios measured in one run:

1. env steps/s with ``observation="state"`` (nothing rendered) against the camera env (88 x 200);
2. a 2-worker ``SubprocVecEnv`` of the state env against 1 worker (wall time: run it on idle cores);
3. the state env with ``privileged_info=True`` (the expert's inputs in every info) against without.

    python -m experiments.bench_rl --steps 600 --traffic dynamic

Random actions with throttle, episodes reset as they end, the same seeds for every configuration.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import vtg_gym  # noqa: E402,F401


def _actions(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    a = np.stack([rng.uniform(-0.3, 0.3, n), rng.uniform(0.3, 0.8, n), np.zeros(n)], axis=1)
    return a.astype(np.float32)


def single_env_steps_per_s(steps: int, **options) -> float:
    env = gym.make("vtg_gym/Drive-v0", **options)
    env.reset(seed=0)
    acts = _actions(steps)
    t0 = time.process_time()
    for a in acts:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    dt = time.process_time() - t0
    env.close()
    return steps / dt


def _factory(options: dict, seed: int):
    def make():
        import vtg_gym  # noqa: F401,F811  (a fresh worker process registers the ids)

        env = gym.make("vtg_gym/Drive-v0", **options)
        env.reset(seed=seed)
        return env
    return make


def vec_env_steps_per_s(steps: int, n_envs: int, **options) -> float:
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    factories = [_factory(options, i) for i in range(n_envs)]
    venv = SubprocVecEnv(factories) if n_envs > 1 else DummyVecEnv(factories)
    venv.reset()
    acts = _actions(steps)
    t0 = time.perf_counter()
    for k in range(steps // n_envs):
        venv.step(np.repeat(acts[k:k + 1], n_envs, axis=0))
    dt = time.perf_counter() - t0
    venv.close()
    return (steps // n_envs) * n_envs / dt


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="python -m experiments.bench_rl", description=__doc__.split("\n")[0])
    p.add_argument("--steps", type=int, default=600, help="env steps per configuration")
    p.add_argument("--traffic", default="empty", help="traffic kind of every env")
    args = p.parse_args(argv)
    camera = single_env_steps_per_s(args.steps, traffic=args.traffic)
    state = single_env_steps_per_s(args.steps, traffic=args.traffic, observation="state")
    print(f"camera env (88x200): {camera:7.1f} steps/s (CPU time)")
    print(f"state env          : {state:7.1f} steps/s (CPU time)")
    print(f"state vs camera: {state / camera:.2f}x")
    one = vec_env_steps_per_s(args.steps, 1, traffic=args.traffic, observation="state")
    two = vec_env_steps_per_s(args.steps, 2, traffic=args.traffic, observation="state")
    print(f"state, 1 env (DummyVecEnv)   : {one:7.1f} steps/s (wall)")
    print(f"state, 2 envs (SubprocVecEnv): {two:7.1f} steps/s (wall)")
    print(f"SubprocVecEnv 2 vs 1: {two / one:.2f}x")
    priv = single_env_steps_per_s(args.steps, traffic=args.traffic, observation="state", privileged_info=True)
    print(f"state env, privileged_info: {priv:7.1f} steps/s (CPU time)")
    print(f"privileged_info on vs off: {priv / state:.2f}x")


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
