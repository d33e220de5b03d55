"""A contact sheet of the five weathers: the same front-camera viewpoint under every weather, one row per
town, as the env's observations (``obs["image"]``).

    python -m vtg_gym.tools.weather_contact_sheet --out pictures [--seed 3] [--steps 25] [--sizes 88x200 264x600]
        [--traffic dynamic]

For each camera size it writes ``weather_contact_sheet_<H>x<W>[_<traffic>].png``. The weather does not touch the
physics, so the same seed and the same actions put the car at the same pose under every weather (the
script checks it). Small images are enlarged with nearest-neighbour so that their pixels stay visible.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np
from PIL import Image, ImageDraw

import vtg_gym  # noqa: F401  (registers the envs)
from vtg_gym.town import available_towns
from vtg_gym.weather.presets import WEATHERS

#: Every step drives straight at this throttle (steer, throttle, brake).
ACTION = np.array([0.0, 0.5, 0.0], np.float32)
LABEL_PX = 16


def weather_views(town: str, size: tuple[int, int], seed: int, steps: int, weathers: list[str],
                  traffic: str = "empty") -> dict[str, np.ndarray]:
    """The front-camera observation after ``steps`` straight steps from ``reset(seed)``, per weather."""
    views, poses = {}, {}
    for name in weathers:
        env = gym.make("vtg_gym/Drive-v0", town=town, weather=name, traffic=traffic,
                       camera=dict(height=size[0], width=size[1]))
        try:
            obs, info = env.reset(seed=seed)
            for _ in range(steps):
                obs, _, term, trunc, info = env.step(ACTION)
                if term or trunc:
                    break
            views[name], poses[name] = obs["image"], info["position"]
        finally:
            env.close()
    first = next(iter(poses.values()))
    for name, pos in poses.items():
        if not np.array_equal(pos, first):
            raise RuntimeError(f"{town}: the viewpoint under {name} differs ({pos} vs {first}); "
                               "the weather must not change the physics")
    return views


def contact_sheet(views: dict[str, dict[str, np.ndarray]], zoom: int = 1) -> Image.Image:
    """Grid image: rows are towns, columns weathers (labelled), cells enlarged ``zoom`` times."""
    towns = list(views)
    weathers = list(next(iter(views.values())))
    h, w = next(iter(views[towns[0]].values())).shape[:2]
    ch, cw, gap, left = h * zoom, w * zoom, 4, 64
    sheet = Image.new("RGB", (left + len(weathers) * (cw + gap), LABEL_PX + len(towns) * (ch + gap)), (255, 255, 255))
    draw = ImageDraw.Draw(sheet)
    for j, name in enumerate(weathers):
        draw.text((left + j * (cw + gap) + 2, 2), name, fill=(0, 0, 0))
    for i, town in enumerate(towns):
        y = LABEL_PX + i * (ch + gap)
        draw.text((4, y + ch // 2 - 6), town, fill=(0, 0, 0))
        for j, name in enumerate(weathers):
            cell = Image.fromarray(views[town][name])
            if zoom != 1:
                cell = cell.resize((cw, ch), Image.NEAREST)
            sheet.paste(cell, (left + j * (cw + gap), y))
    return sheet


def write_contact_sheets(out: Path, sizes: list[tuple[int, int]], seed: int, steps: int,
                         towns: list[str] | None = None, weathers: list[str] | None = None,
                         traffic: str = "empty") -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    towns = towns or available_towns()
    weathers = weathers or list(WEATHERS)
    written = []
    for size in sizes:
        views = {town: weather_views(town, size, seed, steps, weathers, traffic) for town in towns}
        zoom = max(1, 400 // size[1])
        suffix = "" if traffic == "empty" else f"_{traffic}"
        path = out / f"weather_contact_sheet_{size[0]}x{size[1]}{suffix}.png"
        contact_sheet(views, zoom).save(path)
        written.append(path)
    return written


def _size(text: str) -> tuple[int, int]:
    h, w = (int(v) for v in text.lower().split("x"))
    return h, w


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("pictures"), help="output directory (default: pictures)")
    ap.add_argument("--seed", type=int, default=3, help="reset seed: the route and the rain layout (default: 3)")
    ap.add_argument("--steps", type=int, default=25, help="straight steps before the picture (default: 25)")
    ap.add_argument("--sizes", nargs="+", type=_size, default=[(88, 200), (264, 600)],
                    help="camera sizes HxW, one sheet each (default: 88x200 264x600)")
    ap.add_argument("--towns", nargs="+", default=None, choices=available_towns(), help="towns (default: all)")
    ap.add_argument("--traffic", default="empty", help="traffic kind (default: empty)")
    args = ap.parse_args(argv)
    for path in write_contact_sheets(args.out, args.sizes, args.seed, args.steps, args.towns, traffic=args.traffic):
        print(f"wrote {path}")


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
