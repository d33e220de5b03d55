"""Pictures of a drive in dynamic traffic: PNG frames and an animated GIF (front camera, upscaled,
beside a chase view), driven by a small privileged demo driver that follows the route and slows for
vehicles and pedestrians ahead (not the project's expert; just enough to show the traffic).

    python -m vtg_gym.tools.traffic_video --out DIR [--town Town01] [--seed 0] [--steps 450] [--density 0.7]
                                    [--ego-crossings-per-min 6]

Writes ``DIR/<town>_dynamic.gif``, every ``--png-every``-th frame as ``DIR/<town>_frame_NNNN.png`` (and
every 15th for 3 s after a pedestrian steps out in front of the ego) and ``DIR/<town>_summary.txt``
(agents, crossings, when someone stepped out in front of the ego, the closest pedestrian, the outcome).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
from PIL import Image

import vtg_gym  # noqa: F401  (registers the envs)
from vtg_gym.traffic.pedestrians import Mode
from vtg_gym.collision import CollisionClass
from vtg_gym.geometry import pure_pursuit


def demo_action(priv, horizon_s: float = 2.0) -> np.ndarray:
    """Pure pursuit on the route, speed from the route's target and whatever is ahead on it."""
    route, ego, spec = priv.route, priv.ego, priv.vehicle
    s = priv.route_progress_m
    v = max(ego.speed, 0.0)
    look = route.xy[route.index_at(s + max(5.0, 0.9 * v))]
    rel = look - ego.position[:2]
    alpha = math.atan2(rel[1], rel[0]) - ego.yaw
    ld = max(float(np.hypot(*rel)), 1e-3)
    steer = pure_pursuit(alpha, ld, spec.wheelbase_m) / spec.max_steer_rad
    # Obstacles (now and predicted up to horizon_s ahead) near the route ahead.
    lo, hi = route.index_at(s), route.index_at(s + 45.0)
    path, path_s = route.xy[lo:hi + 1], route.s[lo:hi + 1]
    target = priv.config.target_speed_m_s
    gap = np.inf
    for ob in priv.obstacles:
        c, vel = np.asarray(ob.position), np.asarray(ob.velocity)
        for t in np.arange(0.0, horizon_s + 1e-9, 0.5):
            q = c + vel * t
            d = np.linalg.norm(path - q, axis=1)
            near = np.flatnonzero(d < ob.width / 2 + 1.6)
            if len(near):
                gap = min(gap, float(path_s[near[0]] - s) - spec.length_m / 2 - ob.length / 2)
                break
    v_des = min(target, math.sqrt(2.0 * 3.0 * max(gap - 4.0, 0.0)))
    if v_des < 0.3:
        return np.array([steer, 0.0, 1.0], np.float32)
    err = v_des - v
    throttle = float(np.clip(0.4 * err + 0.15, 0.0, 1.0)) if err > -0.3 else 0.0
    brake = float(np.clip(-0.3 * err, 0.0, 1.0)) if err < -0.8 else 0.0
    return np.array([np.clip(steer, -1, 1), throttle, brake], np.float32)


def record(out: Path, town: str, seed: int, steps: int, density: float, png_every: int, scale: int = 3,
           ego_crossings_per_min: float | None = None) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    env = gym.make("vtg_gym/Drive-v0", town=town, traffic="dynamic", traffic_density=density,
                   render_mode="rgb_array", route_length_m=(350.0, 600.0))
    written: list[Path] = []
    frames: list[Image.Image] = []
    closest = np.inf
    outcome = "running"
    crossing_seen: dict[int, int] = {}
    events: list[int] = []
    keep: set[int] = set()
    try:
        base = env.unwrapped
        traffic = base.world.traffic
        if ego_crossings_per_min is not None:
            traffic.crowd.cfg = dataclasses.replace(traffic.crowd.cfg, ego_crossings_per_min=ego_crossings_per_min)
        obs, info = env.reset(seed=seed)
        for k in range(steps):
            priv = base.privileged()
            obs, _, term, trunc, info = env.step(demo_action(priv))
            for ob in priv.obstacles:
                if ob.kind == CollisionClass.PEDESTRIAN:
                    closest = min(closest, float(np.hypot(*(np.asarray(ob.position) - priv.ego.position[:2]))))
            front = Image.fromarray(obs["image"]).resize((obs["image"].shape[1] * scale, obs["image"].shape[0] * scale),
                                                         Image.NEAREST)
            chase = Image.fromarray(env.render())
            canvas = Image.new("RGB", (front.width + chase.width, max(front.height, chase.height)), (20, 20, 20))
            canvas.paste(front, (0, 0))
            canvas.paste(chase, (front.width, 0))
            crowd = traffic.crowd
            for i, trip in crowd.trips.items():
                heading = np.array([math.cos(priv.ego.yaw), math.sin(priv.ego.yaw)])
                ahead = float((trip.crossing.points[1] - priv.ego.position[:2]) @ heading)
                if trip.targeted and crowd.mode[i] == Mode.CROSS and i not in crossing_seen and ahead > 0:
                    crossing_seen[i] = k  # someone steps out in front of the ego: keep the next 3 s
                    events.append(k)
                    keep.update(range(k, k + 46, 15))
            if k % png_every == 0 or k in keep:
                path = out / f"{town}_frame_{k:04d}.png"
                canvas.save(path)
                written.append(path)
            if k % 2 == 0:
                frames.append(canvas.resize((canvas.width // 2, canvas.height // 2), Image.BILINEAR))
            if term or trunc:
                outcome = info.get("outcome", "ended")
                break
        gif = out / f"{town}_dynamic.gif"
        frames[0].save(gif, save_all=True, append_images=frames[1:], loop=0,
                       duration=int(2000 / base.config.control_hz))  # every other step
        written.append(gif)
        summary = out / f"{town}_summary.txt"
        summary.write_text(
            f"town {town} seed {seed} density {density} steps {k + 1} outcome {outcome}\n"
            f"vehicles {int(traffic.fleet.active.sum())} pedestrians {int(traffic.crowd.active.sum())}\n"
            f"crossings started {traffic.crowd.counts}\n"
            f"pedestrians stepping out in front of the ego at steps {events} (frames kept for 3 s after)\n"
            f"closest pedestrian to the ego origin {closest:.1f} m\n")
        written.append(summary)
    finally:
        env.close()
    return written


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, required=True, help="output directory")
    ap.add_argument("--town", default="Town01")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--steps", type=int, default=450, help="control steps (15 per second)")
    ap.add_argument("--density", type=float, default=0.7, help="traffic_density 0..1")
    ap.add_argument("--png-every", type=int, default=30, help="write every n-th frame as a PNG")
    ap.add_argument("--ego-crossings-per-min", type=float, default=None,
                    help="rate of mid-block crossings in front of the ego at density 1 (default: the config's)")
    a = ap.parse_args(argv)
    for path in record(a.out, a.town, a.seed, a.steps, a.density, a.png_every,
                       ego_crossings_per_min=a.ego_crossings_per_min):
        print(f"wrote {path}")


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
