"""Env speed: steps/s of ``vtg_gym/Drive-v0`` against a reference measured in the same process.

The reference is PyBullet's racecar (``pybullet_data/racecar/racecar.urdf``, globalScaling 8, about road
size) on ``plane.urdf``: per control step the same physics substeps as the env (physics_hz /
control_hz at 240 Hz) and one TinyRenderer image of the env camera's size from its front. That is the
floor any PyBullet camera env pays; the ratio shows what the town, the ground casting, the weather and
the traffic add on top.

    python experiments/bench_env.py                 # Town01, default camera, empty traffic, clear_day
    python experiments/bench_env.py --traffic empty dynamic --weathers all
    python experiments/bench_env.py --steps 300 --fast

Prints one line per configuration and the ratio env time / reference time (goal: <= 2x, >= 100 steps/s).
Times are CPU time of this process (``time.process_time``), so other load on the machine does not
distort the ratio; on an idle core wall time is the same.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
from vtg_gym.bullet import pybullet as p  # noqa: E402
import pybullet_data  # noqa: E402

import vtg_gym  # noqa: E402,F401
from vtg_gym.envs.config import DriveConfig  # noqa: E402
from vtg_gym.traffic.kinds import TRAFFIC_KINDS  # noqa: E402
from vtg_gym.weather.presets import WEATHERS  # noqa: E402


def reference_steps_per_s(steps: int, height: int, width: int, substeps: int) -> float:
    c = p.connect(p.DIRECT)
    try:
        p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=c)
        p.setGravity(0, 0, -9.81, physicsClientId=c)
        p.setTimeStep(1 / 240, physicsClientId=c)
        p.loadURDF("plane.urdf", physicsClientId=c)
        car = p.loadURDF("racecar/racecar.urdf", [0, 0, 0.3], globalScaling=8, physicsClientId=c)
        wheels, steering = [2, 3, 5, 7], [4, 6]
        proj = p.computeProjectionMatrixFOV(47.5, width / height, 0.2, 150, physicsClientId=c)
        t0 = time.process_time()
        for k in range(steps):
            for j in wheels:
                p.setJointMotorControl2(car, j, p.VELOCITY_CONTROL, targetVelocity=20.0, force=800.0, physicsClientId=c)
            for j in steering:
                p.setJointMotorControl2(car, j, p.POSITION_CONTROL, targetPosition=0.1 * np.sin(k / 30), physicsClientId=c)
            for _ in range(substeps):
                p.stepSimulation(physicsClientId=c)
            pos, orn = p.getBasePositionAndOrientation(car, physicsClientId=c)
            rot = np.asarray(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
            eye = np.asarray(pos) + rot @ np.array([2.0, 0.0, 1.2])
            view = p.computeViewMatrix(eye.tolist(), (eye + rot[:, 0]).tolist(), [0, 0, 1], physicsClientId=c)
            p.getCameraImage(width, height, view, proj, renderer=p.ER_TINY_RENDERER, shadow=0,
                             flags=p.ER_NO_SEGMENTATION_MASK, physicsClientId=c)
        return steps / (time.process_time() - t0)
    finally:
        p.disconnect(c)


def env_steps_per_s(steps: int, **options) -> float:
    env = gym.make("vtg_gym/Drive-v0", **options)
    try:
        env.reset(seed=0)
        rng = np.random.default_rng(0)
        n = 0
        t0 = time.process_time()
        while n < steps:
            steer = float(np.clip(rng.normal(0, 0.05), -1, 1))
            _, _, term, trunc, _ = env.step(np.array([steer, 0.45, 0.0], np.float32))
            n += 1
            if term or trunc:
                env.reset()
        return steps / (time.process_time() - t0)
    finally:
        env.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=600, help="control steps per measurement")
    ap.add_argument("--town", default="Town01")
    ap.add_argument("--vehicle", default="car")
    ap.add_argument("--resolution", default="88x200", help="camera HxW")
    ap.add_argument("--traffic", nargs="+", default=["empty"], help=f"traffic kinds: {sorted(TRAFFIC_KINDS)}")
    ap.add_argument("--weathers", nargs="+", default=["clear_day"], help="weather names or 'all'")
    ap.add_argument("--fast", action="store_true", help="150 steps per measurement")
    args = ap.parse_args()
    steps = 150 if args.fast else args.steps
    h, w = (int(x) for x in args.resolution.lower().split("x"))
    weathers = list(WEATHERS) if args.weathers == ["all"] else args.weathers
    cfg = DriveConfig()
    substeps = int(round(cfg.physics_hz / cfg.control_hz))
    ref = reference_steps_per_s(steps, h, w, substeps)
    print(f"reference (racecar on plane, {substeps} substeps + {h}x{w} TinyRenderer image): {ref:7.1f} steps/s")
    base = None
    for traffic in args.traffic:
        for weather in weathers:
            sps = env_steps_per_s(steps, town=args.town, vehicle=args.vehicle, traffic=traffic, weather=weather,
                                  camera=dict(height=h, width=w))
            base = base or sps
            print(f"env {args.town} {args.vehicle} traffic={traffic:<8} weather={weather:<13}: {sps:7.1f} steps/s"
                  f"  cost vs reference {ref / sps:4.2f}x  vs first row {base / sps:4.2f}x")


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
