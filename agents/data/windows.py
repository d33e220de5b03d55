"""Per-episode training windows: past motions, future trajectory labels and which steps are samples.

Sample at step t (see ``agents.trajectory.spec``): frames and motions at t-22, t-20, ..., t; labels at
t+2, ..., t+44; all in the body frame at t. In the first 22 steps of an episode the past reaches
before its start: those steps repeat step 0 (``past_steps``), as the driving planner's history does at
the start of an episode (``agents.driving``), so the model also learns to pull away from rest.
Step t is a trajectory sample when its future window lies inside the episode and no step of
t .. t+44 has an active AddNoise perturbation (such a label would teach the perturbation). Steps just
after a perturbation are recovery data: kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agents.trajectory.spec import FUTURE_OFFSETS, PAST_OFFSETS
from vtg_gym.geometry import to_body_frame


@dataclass(frozen=True)
class EpisodeWindows:
    """Windows of every step of one episode (rows where ``in_range`` is False hold zeros)."""

    motions: np.ndarray      # [T, 12, 3] float32: past (x, y, v) in the body frame at t
    future: np.ndarray       # [T, 22, 3] float32: future (x, y, v) in the body frame at t
    in_range: np.ndarray     # [T] bool: the future t .. t+44 is inside the episode (the past is clamped)
    noise_overlap: np.ndarray  # [T] bool: some step in t .. t+44 has noise=True
    valid: np.ndarray        # [T] bool: in_range and not noise_overlap -> a trajectory sample

    @property
    def sample_steps(self) -> np.ndarray:
        return np.flatnonzero(self.valid)


def past_steps(steps: np.ndarray) -> np.ndarray:
    """[N, 12] the steps of the past windows of ``steps``: t-22, t-20, ..., t, clamped to step 0."""
    return np.maximum(np.asarray(steps)[:, None] + np.asarray(PAST_OFFSETS)[None, :], 0)


def noise_overlap(noise: np.ndarray, horizon: int = FUTURE_OFFSETS[-1]) -> np.ndarray:
    """[T] bool: whether any of steps t .. t+horizon (clipped to the episode) has noise."""
    noise = np.asarray(noise, dtype=bool)
    csum = np.concatenate([[0], np.cumsum(noise)])
    t = np.arange(len(noise))
    end = np.minimum(t + horizon + 1, len(noise))
    return (csum[end] - csum[t]) > 0


def recent_noise(noise: np.ndarray, margin: int) -> np.ndarray:
    """[T] bool: whether any of steps t-margin .. t has noise (perturbed or still recovering)."""
    noise = np.asarray(noise, dtype=bool)
    csum = np.concatenate([[0], np.cumsum(noise)])
    t = np.arange(len(noise))
    start = np.maximum(t - margin, 0)
    return (csum[t + 1] - csum[start]) > 0


def episode_windows(position: np.ndarray, yaw: np.ndarray, speed: np.ndarray, noise: np.ndarray) -> EpisodeWindows:
    """Compute the windows of one episode from its world poses, speeds and noise flags."""
    position = np.asarray(position, dtype=np.float64)
    yaw = np.asarray(yaw, dtype=np.float64)
    speed = np.asarray(speed, dtype=np.float64)
    n = len(yaw)
    past = np.asarray(PAST_OFFSETS)
    fut = np.asarray(FUTURE_OFFSETS)
    t = np.arange(n)
    in_range = t + fut[-1] <= n - 1
    overlap = noise_overlap(noise)
    motions = np.zeros((n, len(past), 3), np.float32)
    future = np.zeros((n, len(fut), 3), np.float32)
    rows = np.flatnonzero(in_range)
    if rows.size:
        for idx, out in ((past_steps(rows), motions), (rows[:, None] + fut[None, :], future)):
            body = to_body_frame(position[idx, :2], position[rows, None, :2], yaw[rows, None])
            out[rows, :, :2] = body
            out[rows, :, 2] = speed[idx]
    return EpisodeWindows(motions, future, in_range, overlap, in_range & ~overlap)
