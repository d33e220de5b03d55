"""Sample statistics: counts per split, command and weather, and the normalisation statistics."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from agents.data.offline import EpisodeData, OfflineData
from agents.data.splits import SPLITS
from agents.trajectory.spec import COMMANDS


def sample_counts(data: OfflineData, mask: Callable[[EpisodeData], np.ndarray]) -> dict[str, dict[str, dict[str, int]]]:
    """{"command" | "weather": {row: {split: samples}}} plus {"episodes": {"all": {split: n}}}."""
    out: dict[str, dict[str, dict[str, int]]] = {"command": {}, "weather": {}, "episodes": {"all": {}}}
    for s in SPLITS:
        eps = data.split(s)
        out["episodes"]["all"][s] = len(eps)
        for ep in eps:
            m = np.asarray(mask(ep), bool)
            for c, name in enumerate(COMMANDS):
                row = out["command"].setdefault(name, dict.fromkeys(SPLITS, 0))
                row[s] += int((m & (ep.command == c)).sum())
            row = out["weather"].setdefault(ep.weather, dict.fromkeys(SPLITS, 0))
            row[s] += int(m.sum())
    return out


def format_counts(counts: dict[str, dict[str, dict[str, int]]], title: str, extra: Sequence[tuple[str, dict[str, int]]] = ()) -> str:
    """A plain-text table of ``sample_counts`` output."""
    lines = [title, f"  {'':<24}" + "".join(f"{s:>9}" for s in SPLITS)]
    lines.append(f"  {'episodes':<24}" + "".join(f"{counts['episodes']['all'][s]:>9}" for s in SPLITS))
    for group in ("command", "weather"):
        for row, vals in sorted(counts[group].items()) if group == "weather" else counts[group].items():
            lines.append(f"  {group + ' ' + row:<24}" + "".join(f"{vals[s]:>9}" for s in SPLITS))
    for label, vals in extra:
        lines.append(f"  {label:<24}" + "".join(f"{vals[s]:>9}" for s in SPLITS))
    return "\n".join(lines)


def image_channel_stats(episodes: Sequence[EpisodeData], max_frames: int = 2000) -> tuple[np.ndarray, np.ndarray]:
    """Per-channel mean and std of frames (scaled to [0,1]) over evenly spaced frames of ``episodes``."""
    total = sum(len(ep) for ep in episodes if ep.frames is not None)
    if total == 0:
        raise ValueError("no frames loaded to compute image statistics from")
    every = max(1, total // max_frames)
    s1 = np.zeros(3)
    s2 = np.zeros(3)
    n = 0
    for ep in episodes:
        if ep.frames is None:
            continue
        x = ep.frames[::every].double() / 255.0
        s1 += x.sum(dim=(0, 2, 3)).numpy()
        s2 += x.square().sum(dim=(0, 2, 3)).numpy()
        n += x.shape[0] * x.shape[2] * x.shape[3]
    mean = s1 / n
    return mean, np.sqrt(np.maximum(s2 / n - mean ** 2, 0.0))


def moment_stats(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and std over all leading axes of ``rows`` [..., D]."""
    flat = rows.reshape(-1, rows.shape[-1]).astype(np.float64)
    if flat.shape[0] == 0:
        raise ValueError("no samples to compute statistics from")
    return flat.mean(axis=0), flat.std(axis=0)
