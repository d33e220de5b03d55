"""How large is a pedestrian in the learner's input at the distances where it must brake?

    python -m experiments.pedestrian_pixels [--distances 10 15 20 25 30 40] [--sizes 64x144 88x200]
        [--out experiments/results/pedestrian_pixels]

VTGNet hits pedestrians at full speed (Table IV's Dynamic tasks): its plan does not slow before the
impact. In the benchmark a walker steps out in front of the ego when it is about its stopping
distance away (``vtg_gym.traffic.config.SafetyConfig.ego_stopping_distance``: 22 m at 10 m/s), so the
planner has to see a person at 20-30 m. This renders the front camera of the car at the start of
real episodes (Town01, on its lane, the road ahead straight) with one of the traffic's own people
standing in the middle of the ego's lane ``d`` metres ahead, and once without; the pixels whose depth
changed are the person. It reports, per distance and input size (the camera image resized as
``agents.data.frames.to_model_frames`` resizes it, antialiased bilinear): the pixels at least half
covered by the person, its height and width in pixels, and its contrast (the mean absolute change of
the weathered image over those pixels, 0-255) in each weather.
"""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass, field

import numpy as np
import torch
import torch.nn.functional as F

from agents.data.frames import parse_size
from experiments.result_files import write_results
from vtg_gym.weather.presets import WEATHERS


@dataclass
class PedestrianPixelsConfig:
    """A pedestrian's size and contrast in the camera image at the learner's input sizes."""

    distances: tuple[float, ...] = (10.0, 15.0, 20.0, 25.0, 30.0, 40.0)
    """Distances ahead of the car's front camera [m]."""
    sizes: tuple[str, ...] = ("64x144", "88x200")
    """Input sizes HxW [px] (64x144: the released VTGNet's; 88x200: the camera's own)."""
    episodes: int = 3
    """Episodes (seeds ``seed`` ..) whose first frame sets the scene; each must start on a straight road."""
    seed: int = 0
    """First episode seed."""
    weathers: tuple[str, ...] = field(default_factory=lambda: tuple(WEATHERS))
    """Weathers to render the contrast in."""
    out: str = ""
    """Directory for pedestrian_pixels.md and .json ('' = print only)."""

    def __post_init__(self) -> None:
        if not self.distances or min(self.distances) <= 0:
            raise ValueError(f"distances must be positive metres, got {self.distances}")
        for s in self.sizes:
            parse_size(s, "--sizes")
        unknown = sorted(set(self.weathers) - set(WEATHERS))
        if unknown:
            raise ValueError(f"unknown weathers {unknown}; valid weathers are {sorted(WEATHERS)}")
        if self.episodes < 1:
            raise ValueError(f"episodes must be >= 1, got {self.episodes}")


def resize(a: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """HxW or HxWxC float array -> the same resized as the learner's frames are (antialiased bilinear)."""
    t = torch.from_numpy(np.ascontiguousarray(a, dtype=np.float32))
    t = t[None, None] if t.ndim == 2 else t.permute(2, 0, 1)[None]
    out = F.interpolate(t, size=size, mode="bilinear", align_corners=False, antialias=True)[0]
    return out[0].numpy() if a.ndim == 2 else out.permute(1, 2, 0).numpy()


def footprint(mask: np.ndarray) -> dict[str, int]:
    """Pixels at least half covered, and the height and width [px] of their bounding box."""
    on = mask >= 0.5
    if not on.any():
        return {"pixels": 0, "height_px": 0, "width_px": 0}
    rows, cols = np.flatnonzero(on.any(axis=1)), np.flatnonzero(on.any(axis=0))
    return {"pixels": int(on.sum()), "height_px": int(rows[-1] - rows[0] + 1),
            "width_px": int(cols[-1] - cols[0] + 1)}


class Scene:
    """One episode's first frame with a traffic person that can stand in the ego's lane."""

    def __init__(self, seed: int):
        import gymnasium as gym

        self.seed = seed
        import vtg_gym  # noqa: F401  (registers the envs)

        self.env = gym.make("vtg_gym/Drive-v0", traffic="dynamic", town="Town01", vehicle="car")
        self.env.reset(seed=seed)
        self.base = self.env.unwrapped
        traffic = self.base.world.traffic
        self.bodies = traffic.bodies
        self.person = traffic.n_vehicles  # the first person's body
        pv = self.base.privileged()
        self.route, self.ego, self.s0 = pv.route, pv.ego, pv.route_progress_m

    def straight_for(self, metres: float) -> bool:
        """Whether the route's heading changes by under 2 degrees over the next ``metres``."""
        r = self.route
        s = self.s0 + np.linspace(0.0, metres, 40)
        x, y = np.interp(s, r.s, r.xy[:, 0]), np.interp(s, r.s, r.xy[:, 1])
        heading = np.unwrap(np.arctan2(np.diff(y), np.diff(x)))
        return float(np.ptp(heading)) < np.radians(2.0)

    def place(self, distance_m: float | None) -> None:
        """The person ``distance_m`` ahead of the camera on the route's centre line (None: hidden away)."""
        from vtg_gym.bullet import pybullet as p

        body, client = self.bodies.ids[self.person], self.bodies.client
        if distance_m is None:
            p.resetBasePositionAndOrientation(body, [-1.0e4, -1.0e4, 0.0], [0, 0, 0, 1], physicsClientId=client)
            p.changeVisualShape(body, -1, rgbaColor=[1, 1, 1, 0], physicsClientId=client)
            return
        ahead = distance_m + self.base.vehicle_spec.camera.forward_m
        s = self.s0 + ahead
        r = self.route
        xy = [float(np.interp(s, r.s, r.xy[:, 0])), float(np.interp(s, r.s, r.xy[:, 1]))]
        p.resetBasePositionAndOrientation(body, [*xy, 0.0], [0, 0, 0, 1], physicsClientId=client)
        p.changeVisualShape(body, -1, rgbaColor=[1, 1, 1, 1], physicsClientId=client)

    def frame(self):
        """The raw camera frame (rgb, depth, surface) of the ego's pose."""
        from vtg_gym.sensors.camera import mount_pose

        world = self.base.world
        state = world.ego.state()
        pose = mount_pose(state.position, state.rotation, world.ego.spec.camera)
        return world.render_frame(world.camera, world.ground, pose, self.base.weather.preset.lighting), pose

    def weathered(self, frame, pose, weather: str) -> np.ndarray:
        from vtg_gym.weather.effects import WeatherRenderer
        from vtg_gym.weather.presets import get_weather

        cam = self.base.config.camera  # a fresh renderer per image: the same rain with and without the person
        renderer = WeatherRenderer(get_weather(weather), cam.height, cam.width, cam.far_m, seed=0)
        return renderer.apply(frame, pose).astype(np.float32)

    def close(self) -> None:
        self.env.close()


def straight_scenes(first_seed: int, count: int, metres: float):
    """Yield ``Scene`` s of the first ``count`` episodes from seed ``first_seed`` on whose road ahead is
    straight for ``metres``, each closed once the caller is done with it (its ``seed`` is ``scene.seed``).
    ValueError if 50 seeds a scene do not hold that many."""
    found, seed = 0, first_seed
    while found < count:
        if seed > first_seed + 50 * count:
            raise ValueError(f"found {found} of {count} episodes starting on a straight road within seeds "
                             f"{first_seed}..{seed}")
        scene = Scene(seed)
        try:
            if scene.straight_for(metres):
                found += 1
                yield scene
        finally:
            scene.close()
            seed += 1


def measure(cfg: PedestrianPixelsConfig) -> dict:
    """Per distance and size: mean pixels / height / width over the scenes, and contrast per weather."""
    sizes = {s: parse_size(s) for s in cfg.sizes}
    rows: dict[str, list[dict]] = {}
    used = []
    for scene in straight_scenes(cfg.seed, cfg.episodes, max(cfg.distances) + 10.0):
        used.append(scene.seed)
        scene.place(None)
        empty, pose = scene.frame()
        empty_img = {w: scene.weathered(empty, pose, w) for w in cfg.weathers}
        for d in cfg.distances:
            scene.place(d)
            full, _ = scene.frame()
            scene.place(None)
            mask = (np.abs(full.depth_m - empty.depth_m) > 0.05).astype(np.float32)
            for name, size in sizes.items():
                m = resize(mask, size)
                row = {"seed": scene.seed, "distance_m": d, "size": name, **footprint(m)}
                on = m >= 0.5
                for w in cfg.weathers:
                    diff = np.abs(resize(scene.weathered(full, pose, w), size) - resize(empty_img[w], size))
                    row[f"contrast_{w}"] = round(float(diff[on].mean()), 1) if on.any() else 0.0
                rows.setdefault(f"{name}@{d:g}", []).append(row)
    table = []
    for key, rs in rows.items():
        agg = {"size": rs[0]["size"], "distance_m": rs[0]["distance_m"]}
        for k in rs[0]:
            if k not in ("seed", "distance_m", "size"):
                agg[k] = round(float(np.mean([r[k] for r in rs])), 1)
        table.append(agg)
    table.sort(key=lambda r: (r["size"], r["distance_m"]))
    return {"config": asdict(cfg), "seeds": used, "rows": table}


def to_markdown(result: dict) -> str:
    weathers = result["config"]["weathers"]
    lines = ["# A pedestrian in the learner's input", "",
             f"One of the traffic's people standing in the ego's lane, `distance` ahead of the car's camera, "
             f"at the start of episodes {result['seeds']} (Town01, straight road ahead); mean over them. "
             "`pixels`: at least half covered; `h x w`: bounding box; contrast: mean |change| of the "
             "weathered image over those pixels (0-255).", "",
             "| input | distance [m] | pixels | h x w [px] | " + " | ".join(f"contrast {w}" for w in weathers) + " |",
             "|---|---|---|---|" + "---|" * len(weathers)]
    for r in result["rows"]:
        lines.append(f"| {r['size']} | {r['distance_m']:g} | {r['pixels']:g} | {r['height_px']:g} x {r['width_px']:g} | "
                     + " | ".join(f"{r[f'contrast_{w}']:g}" for w in weathers) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    from agents.dataclass_cli import parse

    try:
        cfg = parse(PedestrianPixelsConfig, argv, prog="python -m experiments.pedestrian_pixels")
        result = measure(cfg)
    except (ValueError, RuntimeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    text = to_markdown(result)
    print(text)
    if cfg.out:
        write_results(cfg.out, "pedestrian_pixels", text, result)
    return 0


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
