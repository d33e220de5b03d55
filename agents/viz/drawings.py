"""Figures 8-9 and 13 of the paper: trajectories on the camera image, attention over the 12 steps.

Colours as the paper: planned trajectory black, ground truth green, uncertainty band red (one sigma;
lateral for keep straight, longitudinal for turns, as the authors' drawing code).
"""

from __future__ import annotations

import numpy as np

from agents.trajectory.spec import COMMANDS, PAST_FRAMES, STRIDE
from agents.viz.camera import Camera


def densify(points: np.ndarray, per_segment: int = 8) -> np.ndarray:
    """[K,D] -> linearly interpolated [(K-1)*per_segment+1, D], starting from the given first point."""
    k = len(points)
    s = np.linspace(0, k - 1, (k - 1) * per_segment + 1)
    return np.stack([np.interp(s, np.arange(k), points[:, d]) for d in range(points.shape[1])], axis=1)


def _path_pixels(camera: Camera, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pts = densify(np.concatenate([[[0.0, 0.0]], xy[:, :2]]))
    u, v, front = camera.project(pts[:, 0], pts[:, 1])
    return u[front], v[front]


def draw_trajectories(ax, image: np.ndarray, camera: Camera, planned: np.ndarray, truth: np.ndarray | None = None,
                      log_var: np.ndarray | None = None, command: int = 2, title: str = "") -> None:
    """Draw on a matplotlib axes: the image, the planned [22,3] path, the ground truth, the band."""
    h, w = image.shape[:2]
    if (h, w) != (camera.height, camera.width):
        raise ValueError(f"image {h}x{w} does not match the camera {camera.height}x{camera.width}")
    ax.imshow(image, extent=(0, w, h, 0), interpolation="bilinear")
    if log_var is not None:
        sigma = np.exp(0.5 * np.asarray(log_var))
        lateral = int(command) == COMMANDS.index("keep_straight")
        axis, s = (0, sigma[:, 0]) if lateral else (1, sigma[:, 1])
        lo, hi = planned[:, :2].copy(), planned[:, :2].copy()
        lo[:, axis] -= s
        hi[:, axis] += s
        ul, vl = _path_pixels(camera, lo)
        uh, vh = _path_pixels(camera, hi)
        if len(ul) and len(uh):
            ax.fill(np.concatenate([ul, uh[::-1]]), np.concatenate([vl, vh[::-1]]), color="red", alpha=0.45, lw=0)
    if truth is not None:
        ax.plot(*_path_pixels(camera, truth), color="#00d000", lw=2.0, label="ground truth")
    ax.plot(*_path_pixels(camera, planned), color="black", lw=2.0, label="planned")
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title, fontsize=8)


def draw_attention(ax, attention: np.ndarray, dt: float = 1 / 15, title: str = "") -> None:
    """Bar chart of the 12 attention weights, oldest step (1) to the current one (12)."""
    steps = np.arange(1, PAST_FRAMES + 1)
    ax.bar(steps, attention, color="#3060c0")
    ax.set_xticks(steps)
    ax.set_xticklabels([f"{k}\n{-(PAST_FRAMES - k) * STRIDE * dt:.1f}s" for k in steps], fontsize=6)
    ax.set_ylim(0, max(float(np.max(attention)) * 1.15, 1.0 / PAST_FRAMES * 1.5))
    ax.axhline(1.0 / PAST_FRAMES, color="grey", lw=0.8, ls="--")
    ax.set_ylabel("attention")
    if title:
        ax.set_title(title, fontsize=9)
