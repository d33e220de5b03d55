"""Weather speed: env steps/s under every weather, and each one's ratio to clear_day, measured in the
same process; plus the CPU cost of ``WeatherRenderer.apply`` alone per frame, without and with the
camera pose (the pose places the sun: see ``WeatherRenderer.apply``).

One env per weather is built up front; then, round after round, each env drives ``--steps`` steps in
turn (the order rotates each round), so that a slow spell of a shared machine hits all weathers alike.
Goal: every weather within 1.3x of clear_day (ratio >= 0.77).

    python experiments/bench_weather.py                     # Town01, 88x200, 5 rounds x 100 steps
    python experiments/bench_weather.py --fast              # 3 rounds x 50 steps
    python experiments/bench_weather.py --town Town02 --resolution 176x400 --traffic empty
"""

from __future__ import annotations

import argparse
import os
import time
import timeit

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import vtg_gym  # noqa: E402,F401
from vtg_gym.sensors.camera import mount_pose  # noqa: E402
from vtg_gym.traffic.kinds import TRAFFIC_KINDS  # noqa: E402
from vtg_gym.weather.effects import WeatherRenderer  # noqa: E402
from vtg_gym.weather.presets import WEATHERS  # noqa: E402


def drive(env, steps: int, rng: np.random.Generator) -> float:
    """Seconds for ``steps`` env steps (resetting whenever an episode ends)."""
    t0 = time.perf_counter()
    for _ in range(steps):
        steer = float(np.clip(rng.normal(0.0, 0.05), -1, 1))
        _, _, term, trunc, _ = env.step(np.array([steer, 0.45, 0.0], np.float32))
        if term or trunc:
            env.reset()
    return time.perf_counter() - t0


def apply_us(env, name: str, repeats: int = 200) -> tuple[float, float]:
    """CPU microseconds per ``WeatherRenderer.apply`` of the env's current frame: (no pose, with pose).
    CPU time (``time.process_time``), best of 3, so that other processes on the machine matter less."""
    base = env.unwrapped
    world, cam = base.world, base.config.camera
    state = world.ego_state()
    pose = mount_pose(state.position, state.rotation, world.ego.spec.camera)
    preset = WEATHERS[name]
    frame = world.render_frame(world.camera, world.ground, pose, preset.lighting)
    wr = WeatherRenderer(preset, cam.height, cam.width, cam.far_m, seed=0, fov_deg=cam.fov_deg)
    plain = min(timeit.repeat(lambda: wr.apply(frame), number=repeats, repeat=3, timer=time.process_time)) / repeats
    posed = min(timeit.repeat(lambda: wr.apply(frame, pose), number=repeats, repeat=3,
                              timer=time.process_time)) / repeats
    return plain * 1e6, posed * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--town", default="Town01")
    ap.add_argument("--vehicle", default="car")
    ap.add_argument("--traffic", default="empty", help=f"traffic kind: {sorted(TRAFFIC_KINDS)}")
    ap.add_argument("--resolution", default="88x200", help="camera HxW")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--steps", type=int, default=100, help="steps per env per round")
    ap.add_argument("--fast", action="store_true", help="3 rounds x 50 steps")
    args = ap.parse_args()
    rounds, steps = (3, 50) if args.fast else (args.rounds, args.steps)
    h, w = (int(v) for v in args.resolution.lower().split("x"))
    names = list(WEATHERS)
    envs = {n: gym.make("vtg_gym/Drive-v0", town=args.town, vehicle=args.vehicle, traffic=args.traffic, weather=n,
                        camera=dict(height=h, width=w)) for n in names}
    try:
        rngs = {n: np.random.default_rng(0) for n in names}
        for n, env in envs.items():
            env.reset(seed=0)
            drive(env, 10, rngs[n])  # warm up
        spent = dict.fromkeys(names, 0.0)
        for r in range(rounds):
            order = names[r % len(names):] + names[:r % len(names)]
            for n in order:
                spent[n] += drive(envs[n], steps, rngs[n])
        sps = {n: rounds * steps / spent[n] for n in names}
        print(f"{args.town} {args.vehicle} traffic={args.traffic} {h}x{w}: {rounds} rounds x {steps} steps per weather")
        print(f"{'weather':<14}{'steps/s':>9}{'vs clear_day':>14}{'apply us':>10}{'+pose us':>10}")
        worst = 1.0
        for n in names:
            ratio = sps[n] / sps["clear_day"]
            worst = min(worst, ratio)
            plain, posed = apply_us(envs[n], n)
            print(f"{n:<14}{sps[n]:9.1f}{ratio:13.2f}x{plain:10.0f}{posed:10.0f}")
        print(f"slowest weather: {1 / worst:.2f}x the time of clear_day per step (goal <= 1.30x): "
              f"{'ok' if 1 / worst <= 1.3 else 'FAIL'}")
    finally:
        for env in envs.values():
            env.close()


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
