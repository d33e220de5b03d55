"""What is drawn over recorded frames, in one place for every caller: the route ahead (and an agent's
planned trajectory with its uncertainty band) on the chase view, a text panel (time, command, speed against the target, the AddNoise perturbation while it is
active: the intended steer beside the applied one) and, on the last frame, the outcome with the
collision class. ``compose`` puts the front camera (scaled to the chase view's height) beside the
chase view. Needs OpenCV (extra ``video``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from vtg_gym.render.video import require_cv2
from vtg_gym.sensors.camera import CameraConfig, CameraPose

ROUTE_RGB = (40, 200, 255)  #: the route ahead
PLAN_RGB = (255, 150, 0)  #: an agent's planned trajectory
BAND_RGB = (255, 210, 120)  #: its +-1 sigma band
PANEL_RGB = (255, 255, 255)  #: text
ALERT_RGB = (255, 80, 60)  #: the perturbation, a failure


def project_world(config: CameraConfig, pose: CameraPose, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World points (N, 3) [m] -> pixel coordinates (N, 2) in ``config``'s image at ``pose``, and
    whether each lies at least 0.5 m in front of the camera."""
    k = config.intrinsics()
    forward = np.asarray(pose.forward, float)
    up = np.asarray(pose.up, float)
    right = np.cross(forward, up)
    v = np.asarray(points, float) - np.asarray(pose.eye, float)[None, :]
    z = v @ forward
    front = z > 0.5
    z = np.where(front, z, 1.0)
    u = k[0, 0] * (v @ right) / z + k[0, 2]
    w = k[1, 1] * (-(v @ up)) / z + k[1, 2]
    return np.stack([u, w], axis=1), front


def draw_path(image: np.ndarray, uv: np.ndarray, front: np.ndarray, rgb: tuple[int, int, int],
              thickness: int = 2) -> None:
    """A polyline through the points in front of the camera, in place."""
    pts = np.round(uv[front]).astype(np.int32)
    if len(pts) >= 2:
        require_cv2().polylines(image, [pts.reshape(-1, 1, 2)], False, rgb, thickness, lineType=16)


def panel_lines(info: dict[str, Any], target_kmh: float) -> list[str]:
    """The text panel of one step, from the env's (and AddNoise's) ``info``."""
    lines = [f"t {info.get('time_s', 0.0):5.1f} s   {info.get('command_name', '?'):>8}",
             f"speed {info.get('speed', 0.0) * 3.6:5.1f} / {target_kmh:.0f} km/h"]
    if info.get("noise_active"):
        lines.append(f"NOISE steer {info.get('steer_intended', 0.0):+.2f} -> {info.get('steer_applied', 0.0):+.2f}")
    if "outcome" in info:
        collision = info.get("collision", "none")
        lines.append(info["outcome"].upper() + (f" ({collision})" if collision not in ("none", None) else ""))
    return lines


def draw_panel(image: np.ndarray, lines: list[str]) -> None:
    """Text lines at the top left over a dark band, in place (alerts in red)."""
    cv2 = require_cv2()
    scale, height = 0.45, 16
    band = image[: 6 + height * len(lines), : 230]
    band[:] = (band * 0.4).astype(np.uint8)
    for i, text in enumerate(lines):
        alert = text.startswith("NOISE") or text.split(" ")[0] in ("COLLISION", "OFF_ROUTE", "TIMEOUT")
        cv2.putText(image, text, (5, 14 + height * i), cv2.FONT_HERSHEY_SIMPLEX, scale,
                    ALERT_RGB if alert else PANEL_RGB, 1, cv2.LINE_AA)


def compose(camera: np.ndarray | None, chase: np.ndarray) -> np.ndarray:
    """The front camera scaled to the chase view's height (nearest pixel, to show what the agent sees),
    beside the chase view; the chase view alone when there is no camera image."""
    if camera is None:
        return chase
    h = chase.shape[0]
    w = max(2, 2 * round(camera.shape[1] * h / camera.shape[0] / 2))  # even: MP4 codecs need even sizes
    scaled = require_cv2().resize(np.ascontiguousarray(camera), (w, h), interpolation=0)  # INTER_NEAREST
    return np.concatenate([scaled, chase], axis=1)


def draw_attention(image: np.ndarray, weights: np.ndarray, cell_px: int = 12) -> None:
    """An agent's attention over its past frames as a strip of cells at the bottom left, in place: the
    oldest frame left, the current one right, each cell's brightness its weight over the largest
    (VTGNet's softmax over the 12 past steps), under a label."""
    cv2 = require_cv2()
    w = np.asarray(weights, float).reshape(-1)
    if w.size == 0 or not np.all(np.isfinite(w)):
        return
    level = w / w.max() if w.max() > 0 else np.zeros_like(w)
    h, width = image.shape[:2]
    top = h - cell_px - 4
    left = 4
    if top < 16 or left + cell_px * w.size > width:
        return
    band = image[top - 14: h, : left + cell_px * w.size + 4]
    band[:] = (band * 0.4).astype(np.uint8)
    cv2.putText(image, "attention (past -> now)", (left, top - 3), cv2.FONT_HERSHEY_SIMPLEX, 0.35,
                PANEL_RGB, 1, cv2.LINE_AA)
    for k, a in enumerate(level):
        x0 = left + k * cell_px
        image[top: top + cell_px, x0 + 1: x0 + cell_px - 1] = np.asarray(PLAN_RGB, float) * (0.15 + 0.85 * a)
