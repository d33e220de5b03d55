"""Choosing typical test samples to draw: per category, the one nearest the category's median error."""

from __future__ import annotations

import numpy as np

from agents.evaluate import Predictions
from agents.metrics import per_sample_metrics

CATEGORIES = ("turn left", "turn right", "slowing down", "lane keeping")


def category_masks(pred: Predictions) -> dict[str, np.ndarray]:
    dv = pred.target[:, -1, 2] - pred.v0
    straight = pred.command == 2
    return {"turn left": pred.command == 0, "turn right": pred.command == 1,
            "slowing down": straight & (dv < -2.0), "lane keeping": straight & (np.abs(dv) < 1.0)}


def typical(pred: Predictions, mask: np.ndarray) -> int | None:
    """Index of the sample in ``mask`` whose E_ad is nearest the median of ``mask`` (None if empty)."""
    idx = np.flatnonzero(mask)
    if idx.size == 0:
        return None
    e = per_sample_metrics(pred.trajectory[idx], pred.target[idx], pred.v0[idx], pred.point_dt)["e_ad"]
    return int(idx[np.argmin(np.abs(e - np.median(e)))])


class RawImages:
    """Camera images at their recorded size, read once per episode."""

    def __init__(self, data):
        self.data = data
        self._cache: dict[int, np.ndarray] = {}

    def __call__(self, episode: int, step: int) -> np.ndarray:
        if episode not in self._cache:
            self._cache[episode] = self.data.raw_images(episode)
        return self._cache[episode][step]
