"""Write PNGs that show the world: each town from above with a planned route drawn on it, and the
front camera's and a chase camera's view at the start of that route.

    python -m vtg_gym.tools.pictures --out pictures [--towns Town01 Town02] [--seed 0]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np
from PIL import Image, ImageDraw

import vtg_gym  # noqa: F401  (registers the envs)
from vtg_gym.render.ground import RESOLUTIONS_M, ground_map
from vtg_gym.routing.command import Command
from vtg_gym.town import available_towns, load_town

COMMAND_COLORS = {Command.LEFT: (255, 140, 0), Command.RIGHT: (200, 0, 200), Command.STRAIGHT: (230, 20, 20)}
PROP_COLORS = {"building": (120, 90, 80), "tree": (20, 110, 20), "lamp": (40, 40, 40), "pole": (110, 80, 50),
               "fence": (90, 90, 100)}


def town_map(town_name: str, route=None, scale_px_per_m: float = 2.5) -> Image.Image:
    """A top-down picture of a town: ground, props, lane centre lines and (optionally) a route."""
    town = load_town(town_name)
    gm = ground_map(town)
    level = 1
    img = Image.fromarray(gm.colors[level][::-1]).convert("RGB")  # north up
    f = scale_px_per_m * RESOLUTIONS_M[level]
    img = img.resize((int(img.width * f), int(img.height * f)), Image.NEAREST)
    h = img.height
    draw = ImageDraw.Draw(img)

    def px(x: float, y: float) -> tuple[float, float]:
        return (x - gm.x0) * scale_px_per_m, h - (y - gm.y0) * scale_px_per_m

    for lane in town.graph.lanes:
        draw.line([px(*p) for p in lane.points[::4]], fill=(255, 255, 255) if lane.kind == "road" else (180, 180, 255), width=1)
    for prop in town.props:
        c, s = np.cos(prop.yaw), np.sin(prop.yaw)
        lx, ly = prop.size[0] / 2, prop.size[1] / 2
        corners = [(prop.position[0] + c * a - s * b, prop.position[1] + s * a + c * b)
                   for a, b in ((-lx, -ly), (lx, -ly), (lx, ly), (-lx, ly))]
        draw.polygon([px(*q) for q in corners], fill=PROP_COLORS[prop.kind])
    if route is not None:
        for i in range(0, len(route.xy) - 2, 2):
            draw.line([px(*route.xy[i]), px(*route.xy[i + 2])], fill=COMMAND_COLORS[Command(int(route.command[i]))], width=4)
        for xy, color in ((route.xy[0], (0, 200, 0)), (route.goal, (0, 0, 255))):
            x, y = px(*xy)
            draw.ellipse([x - 7, y - 7, x + 7, y + 7], fill=color, outline=(0, 0, 0))
    return img


def write_pictures(out: Path, towns: list[str], seed: int, steps: int = 20) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name in towns:
        env = gym.make("vtg_gym/Drive-v0", town=name, render_mode="rgb_array", camera=dict(height=176, width=400))
        obs, info = env.reset(seed=seed)
        base = env.unwrapped
        for _ in range(steps):  # roll forward a little so the view is not from a standstill
            obs, *_ = env.step(np.array([0.0, 0.5, 0.0], np.float32))
        paths = {
            f"{name}_map.png": town_map(name, base.route),
            f"{name}_camera.png": Image.fromarray(obs["image"]),
            f"{name}_chase.png": Image.fromarray(env.render()),
        }
        for fname, im in paths.items():
            im.save(out / fname)
            written.append(out / fname)
        env.close()
    return written


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("pictures"), help="output directory (default: pictures)")
    ap.add_argument("--towns", nargs="+", default=available_towns(), choices=available_towns(), help="towns to draw")
    ap.add_argument("--seed", type=int, default=0, help="reset seed of the route (default: 0)")
    args = ap.parse_args(argv)
    for path in write_pictures(args.out, args.towns, args.seed):
        print(f"wrote {path}")


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
