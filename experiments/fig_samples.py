"""Figs. 8-9 (and 11): generated trajectories drawn on the camera image, as the paper draws them:
planned black, ground truth green, one-sigma uncertainty band red, projected with the episode camera.

    python -m experiments.fig_samples --data DATA      |      python -m experiments.fig_samples --fast

Writes OUT/fig8_baselines.png (categories x models), OUT/fig9_environments.png (weathers x
categories, VTGNet) and OUT/fig11_ablations.png (categories x M0-M3). Samples are chosen by VTGNet's
error: per category (and weather), the test sample nearest the median.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from agents.viz.camera import Camera  # noqa: E402
from agents.viz.drawings import draw_trajectories  # noqa: E402
from experiments.samples import CATEGORIES, RawImages, category_masks, typical  # noqa: E402
from experiments.study import (ABLATIONS, BASELINES, DISPLAY, open_data, parse_study,  # noqa: E402
                               predictions_for, save_figure)


def _grid(rows: int, cols: int, aspect: float):
    fig, axes = plt.subplots(rows, cols, figsize=(2.6 * cols, 2.6 * aspect * rows + 0.4), squeeze=False)
    return fig, axes


def _panel(ax, pred, i, data, images, title):
    ep = int(pred.episode[i])
    cam = Camera.from_attrs(data.episodes[ep].attrs)
    lv = None if pred.log_var is None else pred.log_var[i]
    draw_trajectories(ax, images(ep, int(pred.step[i])), cam, pred.trajectory[i], pred.target[i], lv,
                      int(pred.command[i]), title)


def model_grid(cfg, data, images, preds, chosen, names, path):
    cats = [c for c in CATEGORIES if chosen.get(c) is not None]
    cam = Camera.from_attrs(data.episodes[0].attrs)
    fig, axes = _grid(len(cats), len(names), cam.height / cam.width)
    for r, cat in enumerate(cats):
        for c, name in enumerate(names):
            _panel(axes[r, c], preds[name], chosen[cat], data, images, f"{DISPLAY[name]}: {cat}")
    save_figure(fig, path, dpi=140)


def main(argv: list[str] | None = None) -> None:
    cfg = parse_study(argv, "python -m experiments.fig_samples", __doc__)
    data = open_data(cfg)
    images = RawImages(data)
    preds = {n: predictions_for(n, cfg, data) for n in dict.fromkeys(BASELINES + ABLATIONS)}
    vtg = preds["vtgnet"]
    masks = category_masks(vtg)
    chosen = {c: typical(vtg, m) for c, m in masks.items()}
    out = Path(cfg.out)
    model_grid(cfg, data, images, preds, chosen, BASELINES, out / "fig8_baselines.png")
    model_grid(cfg, data, images, preds, chosen, ABLATIONS, out / "fig11_ablations.png")
    weathers = sorted(set(vtg.weather.tolist()))
    cam = Camera.from_attrs(data.episodes[0].attrs)
    fig, axes = _grid(len(weathers), len(CATEGORIES), cam.height / cam.width)
    for r, w in enumerate(weathers):
        for c, cat in enumerate(CATEGORIES):
            i = typical(vtg, masks[cat] & (vtg.weather == w))
            if i is None:
                axes[r, c].axis("off")
                axes[r, c].set_title(f"{w}: no {cat}", fontsize=8)
            else:
                _panel(axes[r, c], vtg, i, data, images, f"{w}: {cat}")
    save_figure(fig, out / "fig9_environments.png", dpi=140)
    assert np.isfinite(vtg.trajectory).all()


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
