"""Recovery in recorded data: does the ego return to the lane centre after each AddNoise perturbation?

For every perturbation (a maximal run of ``noise`` steps) that ends at least ``window_s`` before the
episode does, ``recovery_time_s`` is the time from its end until ``|lane_offset| <= tolerance_m``
(0 if it never left; ``inf`` if not within ``window_s``). ``exact_noise`` checks that the applied
steering differs from the expert's exactly on noise steps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Perturbation:
    episode_id: int
    start: int
    end: int  # first step after the perturbation
    peak_offset_m: float  # largest |lane offset| from the start until recovery (or the window's end)
    recovery_time_s: float  # inf if not recovered within the window


def noise_runs(noise: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) of every run of True in ``noise``; end is exclusive."""
    n = np.concatenate([[False], np.asarray(noise, bool), [False]])
    d = np.diff(n.astype(np.int8))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist()))


def perturbations(episode_id: int, noise: np.ndarray, lane_offset: np.ndarray, dt: float, tolerance_m: float = 0.5,
                  window_s: float = 3.0) -> tuple[list[Perturbation], int]:
    """Measured perturbations of one episode, and how many were censored by the episode's end."""
    out, censored = [], 0
    w = int(round(window_s / dt))
    off = np.abs(np.asarray(lane_offset, float))
    for start, end in noise_runs(noise):
        if end + w > len(off):
            censored += 1
            continue
        after = off[end:end + w + 1]
        ok = np.flatnonzero(after <= tolerance_m)
        rec = ok[0] * dt if len(ok) else np.inf
        stop = end + (ok[0] if len(ok) else w) + 1
        out.append(Perturbation(episode_id, start, end, float(off[start:stop].max()), float(rec)))
    return out, censored


def exact_noise(action: np.ndarray, expert_action: np.ndarray, noise: np.ndarray) -> dict[str, int]:
    """Counts of steps where applied and expert steering differ / agree, split by the noise flag.
    ``clipped_in_noise``: noise steps where they agree because the sum hit the steering limit."""
    differ = np.asarray(action)[:, 0] != np.asarray(expert_action)[:, 0]
    noise = np.asarray(noise, bool)
    at_limit = np.abs(np.asarray(action)[:, 0]) >= 1.0
    return {
        "noise_steps": int(noise.sum()),
        "noise_steps_differing": int((differ & noise).sum()),
        "clipped_in_noise": int((~differ & noise & at_limit).sum()),
        "clean_steps": int((~noise).sum()),
        "clean_steps_differing": int((differ & ~noise).sum()),
        "throttle_brake_differing": int((np.asarray(action)[:, 1:] != np.asarray(expert_action)[:, 1:]).any(1).sum()),
    }


def dataset_recovery(ds, tolerance_m: float = 0.5, window_s: float = 3.0) -> dict:
    """Recovery statistics over a whole dataset (``vtg_gym.dataset.load``)."""
    perts: list[Perturbation] = []
    censored = 0
    counts = {}
    for ep in ds:
        p, c = perturbations(ep.attrs["episode_id"], ep["noise"], ep["lane_offset"], float(ep.attrs["dt"]),
                             tolerance_m, window_s)
        perts += p
        censored += c
        for k, v in exact_noise(ep["action"], ep["expert_action"], ep["noise"]).items():
            counts[k] = counts.get(k, 0) + v
    rec = np.array([p.recovery_time_s for p in perts])
    peaks = np.array([p.peak_offset_m for p in perts])
    finite = rec[np.isfinite(rec)]
    return {
        "perturbations": len(perts), "censored_at_episode_end": censored,
        "recovered_within_window": int(np.isfinite(rec).sum()),
        "recovered_fraction": float(np.isfinite(rec).mean()) if len(rec) else float("nan"),
        "left_tolerance": int((peaks > tolerance_m).sum()),
        "recovery_time_s": {"median": float(np.median(finite)) if len(finite) else float("nan"),
                            "p95": float(np.percentile(finite, 95)) if len(finite) else float("nan"),
                            "max": float(finite.max()) if len(finite) else float("nan")},
        "peak_offset_m": {"median": float(np.median(peaks)) if len(peaks) else float("nan"),
                          "p95": float(np.percentile(peaks, 95)) if len(peaks) else float("nan"),
                          "max": float(peaks.max()) if len(peaks) else float("nan")},
        "steering": counts, "not_recovered": [p for p in perts if not np.isfinite(p.recovery_time_s)],
        "tolerance_m": tolerance_m, "window_s": window_s,
    }
