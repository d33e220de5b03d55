"""The final colour grade, and the move from the planar float image to the uint8 H x W x 3 observation.

Order: vignette, lift (planar, cheap), then saturation and gain as one 3 x 3 colour matrix, whose
product also interleaves the channels (one small BLAS call instead of a strided copy), then the tone
curve and the conversion to uint8. A per-pixel power (a true gamma) would cost more than all the other
effects together, so the tone curve is a quadratic: out = x (1 - tone + tone x) on 0..1, which keeps
black and white and, for tone > 0, darkens the mid-tones like a gamma > 1 (tone 0.13 is close to
gamma 1.1, 0.25 to gamma 1.2).
"""

from __future__ import annotations

import numpy as np

from vtg_gym.weather.presets import Grade

LUMA = (0.299, 0.587, 0.114)


def color_matrix(grade: Grade) -> np.ndarray:
    """3 x 3 matrix: each channel mixed towards the luma by the saturation, then scaled by its gain."""
    s = grade.saturation
    sat = s * np.eye(3) + (1.0 - s) * np.tile(np.asarray(LUMA), (3, 1))
    return (np.diag(grade.gain) @ sat).astype(np.float32)


def vignette_map(strength: float, height: int, width: int) -> np.ndarray:
    """(H, W) brightness factor: 1 in the centre, 1 - strength in the corners."""
    y = (np.arange(height) + 0.5) / height * 2 - 1
    x = (np.arange(width) + 0.5) / width * 2 - 1
    r2 = (x[None, :] ** 2 + y[:, None] ** 2) / 2.0  # 1 in the corners
    return (1.0 - strength * r2 ** 1.5).astype(np.float32)


class Grader:
    """Turns a planar float32 image (3, H, W) in 0..255 into the graded uint8 H x W x 3 observation."""

    def __init__(self, grade: Grade, height: int, width: int):
        if not -1.0 <= grade.tone <= 1.0:
            raise ValueError(f"Grade.tone must be within -1..1 (a monotonic curve), got {grade.tone}")
        self.grade = grade
        self.height, self.width = height, width
        self._matrix_t = np.ascontiguousarray(color_matrix(grade).T)
        self._vignette = vignette_map(grade.vignette, height, width) if grade.vignette > 0 else None
        lift = np.asarray(grade.lift, np.float32)
        self._lift = None
        if lift.any():
            self._lift = ((1.0 - lift)[:, None, None], (255.0 * lift)[:, None, None])

    def apply(self, img: np.ndarray) -> np.ndarray:
        """The uint8 observation of ``img`` (which may be modified)."""
        if self._vignette is not None:
            img = img * self._vignette
        if self._lift is not None:
            scale, offset = self._lift
            img = img * scale + offset
        rgb = img.reshape(3, -1).T @ self._matrix_t  # (H W, 3), C-contiguous: interleaved
        np.maximum(rgb, 0.0, out=rgb)
        np.minimum(rgb, 255.0, out=rgb)
        t = self.grade.tone
        if t != 0.0:
            rgb *= (1.0 - t) + rgb * (t / 255.0)
        return rgb.astype(np.uint8).reshape(self.height, self.width, 3)
