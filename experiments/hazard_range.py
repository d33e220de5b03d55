"""How far ahead does the hazard watch find a walker in the path, and how well does it place it?

    python -m experiments.hazard_range --checkpoint runs/hazard/best.pt [--distances 5 10 15 20 25 30 40]
        [--episodes 3] [--out experiments/results/hazard_watch]

As ``experiments.pedestrian_pixels`` does, this renders the car's front camera at the start of real
episodes (Town01, on its lane, the road ahead straight) with one of the traffic's people standing in the
middle of the ego's lane ``d`` metres ahead of the camera, in each weather, and once with nobody there.
The hazard watch (``agents.hazard``) reads each image with a straight plan along the lane: per distance
and weather it reports the share of images in which it finds the walker (a find in the corridor within
``tolerance`` of its true distance ahead of the car's front, which is ``d`` less the front's 0.35 m ahead
of the camera) and the median distance it places it at; on the empty images (``d`` 0), the share with any
find in the corridor within 20 m (all of them false: a vehicle far down the road is found too).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from experiments.pedestrian_pixels import straight_scenes
from experiments.result_files import report_main
from vtg_gym.weather.presets import WEATHERS


@dataclass
class HazardRangeConfig:
    """The hazard watch's detection range for a walker standing in the lane."""

    checkpoint: str = ""
    """The hazard network (``python -m agents.hazard.train``'s best.pt; '' = the released one)."""
    distances: tuple[float, ...] = (5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 40.0)
    """Distances ahead of the car's front camera [m]."""
    episodes: int = 3
    """Episodes (seeds ``seed`` ..) whose first frame sets the scene; each must start on a straight road."""
    seed: int = 0
    """First episode seed."""
    weathers: tuple[str, ...] = field(default_factory=lambda: tuple(WEATHERS))
    """Weathers to render in."""
    tolerance: float = 0.25
    """A find within this share of the true distance (at least 1.5 m) is the walker."""
    out: str = ""
    """Directory for hazard_range.md and .json ('' = print only)."""

    def __post_init__(self) -> None:
        if not self.distances or min(self.distances) <= 0:
            raise ValueError(f"distances must be positive metres, got {self.distances}")
        unknown = sorted(set(self.weathers) - set(WEATHERS))
        if unknown:
            raise ValueError(f"unknown weathers {unknown}; valid weathers are {sorted(WEATHERS)}")
        if self.episodes < 1:
            raise ValueError(f"episodes must be >= 1, got {self.episodes}")


def measure(cfg: HazardRangeConfig) -> dict:
    from agents.hazard.corridor import path_coordinates
    from agents.hazard.watch import HazardWatch, HazardWatchOptions
    from vtg_gym.agent import describe

    watch = HazardWatch.load(HazardWatchOptions(checkpoint=cfg.checkpoint, confirm_steps=1))
    path = np.stack([np.zeros(22), np.linspace(2.0, 44.0, 22)], 1)  # straight on along the lane
    found: dict[tuple[str, float], list[float | None]] = {}
    used = []
    for scene in straight_scenes(cfg.seed, cfg.episodes, max(cfg.distances) + 10.0):
        used.append(scene.seed)
        watch.reset(describe(scene.env))
        front = scene.base.vehicle_spec.length_m / 2 - scene.base.vehicle_spec.camera.forward_m
        for d in (0.0, *cfg.distances):
            scene.place(d or None)
            frame, pose = scene.frame()
            true = d - front
            for w in cfg.weathers:
                image = np.clip(scene.weathered(frame, pose, w), 0, 255).astype(np.uint8)
                along, offset = path_coordinates(watch.feet(image), path)
                ahead = along[offset <= watch.half_width_m + watch.options.lateral_margin_m] - watch.front_m
                near = np.abs(ahead - true) <= max(1.5, cfg.tolerance * true) if d else ahead <= 20.0
                found.setdefault((w, d), []).append(float(ahead[near][np.argmin(np.abs(ahead[near] - true))])
                                                    if near.any() else None)
    rows = []
    for (w, d), dists in sorted(found.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        hits = [x for x in dists if x is not None]
        rows.append({"weather": w, "distance_m": d, "true_m": round(d - front, 2) if d else None,
                     "found": len(hits) / len(dists),
                     "median_m": round(float(np.median(hits)), 2) if hits else None})
    return {"config": asdict(cfg), "seeds": used, "rows": rows}


def to_markdown(result: dict) -> str:
    weathers = result["config"]["weathers"]
    by = {(r["weather"], r["distance_m"]): r for r in result["rows"]}
    distances = sorted({r["distance_m"] for r in result["rows"]})
    lines = ["# The hazard watch's range for a walker in the lane", "",
             f"A person standing in the middle of the car's lane, `d` ahead of its camera, at the start of episodes "
             f"{result['seeds']} (Town01, straight road ahead). Each cell: the share of the images in which the "
             "watch finds the walker in the corridor of a straight plan (a find within "
             f"{result['config']['tolerance']:.0%} of its true distance, at least 1.5 m), and the median distance "
             "it places it at, ahead of the car's front [m]; `d` 0: nobody there, the share with a find within 20 m.",
             "",
             "| d [m] | true distance [m] | " + " | ".join(weathers) + " |", "|---|---|" + "---|" * len(weathers)]
    for d in distances:
        true = by[(weathers[0], d)]["true_m"]
        cells = []
        for w in weathers:
            r = by[(w, d)]
            cells.append(f"{r['found']:.0%}" + (f" at {r['median_m']:g}" if r["median_m"] is not None else ""))
        lines.append(f"| {d:g} | {'' if true is None else f'{true:g}'} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    return report_main(HazardRangeConfig, argv, "python -m experiments.hazard_range", "hazard_range", measure,
                       lambda result, cfg: to_markdown(result))


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
