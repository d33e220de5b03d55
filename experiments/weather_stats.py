"""Per-weather image statistics of real front-camera observations, in both towns.

For each town and weather: the same viewpoints (seeds x checkpoint steps, driving straight), and per
weather the mean colour, luminance, warmth (mean R - mean B), RMS contrast and far-field contrast
(depth >= 40 m, sky included); then the checks the weather tests make: every pair of weathers differs,
foggy_day has a clearly lower far-field contrast than clear_day, sunsets are warmer and darker than days.

    python experiments/weather_stats.py            # 4 seeds x 3 checkpoints per cell
    python experiments/weather_stats.py --fast     # 2 seeds x 2 checkpoints
"""

from __future__ import annotations

import argparse
import itertools
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from vtg_gym.town import available_towns  # noqa: E402
from vtg_gym.weather.presets import WEATHERS  # noqa: E402
from vtg_gym.weather.stats import ImageStats, env_weather_stats  # noqa: E402

DAYS = ("clear_day", "foggy_day", "rainy_day")
SUNSETS = ("clear_sunset", "rainy_sunset")
#: Weathers must differ by more than this in some channel of their mean colour (0..255).
MIN_COLOUR_DIFF = 8.0


def checks(table: dict[str, ImageStats]) -> list[tuple[str, bool]]:
    """The claims about one town's table, each with whether it holds."""
    diffs = {(a, b): float(np.abs(np.subtract(table[a].mean_rgb, table[b].mean_rgb)).max())
             for a, b in itertools.combinations(table, 2)}
    (a, b), least = min(diffs.items(), key=lambda kv: kv[1])
    out = [(f"every pair of weathers differs in mean colour by > {MIN_COLOUR_DIFF:.0f} "
            f"(closest: {a} vs {b}, {least:.1f})", least > MIN_COLOUR_DIFF)]
    fog, clear = table["foggy_day"].far_contrast, table["clear_day"].far_contrast
    out.append((f"foggy_day far contrast {fog:.3f} < 0.5 x clear_day {clear:.3f}", fog < 0.5 * clear))
    for s, d in itertools.product(SUNSETS, DAYS):
        ws, wd, ls, ld = table[s].warmth, table[d].warmth, table[s].luminance, table[d].luminance
        out.append((f"{s} warmer than {d} ({ws:.1f} > {wd:.1f})", ws > wd))
        out.append((f"{s} darker than {d} ({ls:.1f} < {ld:.1f})", ls < ld))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fast", action="store_true", help="2 seeds x 2 checkpoints per cell")
    ap.add_argument("--towns", nargs="+", default=available_towns(), choices=available_towns())
    ap.add_argument("--resolution", default="88x200", help="camera HxW (default 88x200)")
    args = ap.parse_args()
    seeds, checkpoints = ((0, 1), (8, 20)) if args.fast else ((0, 1, 2, 3), (8, 20, 40))
    h, w = (int(v) for v in args.resolution.lower().split("x"))
    failed = 0
    for town in args.towns:
        table = {name: env_weather_stats(town, name, seeds, checkpoints, camera=dict(height=h, width=w))
                 for name in WEATHERS}
        print(f"\n{town}, {h}x{w}, seeds {seeds}, steps {checkpoints}")
        print(f"{'weather':<14}{'mean R':>8}{'mean G':>8}{'mean B':>8}{'luma':>8}{'warmth':>8}"
              f"{'contrast':>10}{'far contr':>11}")
        for name, st in table.items():
            r, g, b = st.mean_rgb
            print(f"{name:<14}{r:8.1f}{g:8.1f}{b:8.1f}{st.luminance:8.1f}{st.warmth:8.1f}"
                  f"{st.contrast:10.3f}{st.far_contrast:11.3f}")
        for text, ok in checks(table):
            failed += not ok
            print(f"  [{'ok' if ok else 'FAIL'}] {text}")
    print("\nall checks hold" if not failed else f"\n{failed} checks FAILED")
    raise SystemExit(1 if failed else 0)


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
