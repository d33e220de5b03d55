"""Where the horizon is in a frame, measured from the depth buffer of its ground pixels.

The ground is the plane z = 0. For a pinhole camera at height h, a ground pixel at depth t (along the
optical axis) satisfies 1 / t = -d_z / h, where d_z is the vertical component of the pixel's ray
(forward + u right - v up). That is affine in the pixel coordinates, so on the ground

    1 / depth = a + b * col + c * row      (col, row relative to the image centre)

exactly, and the horizon is the line where it reaches zero: row = -(a + b col) / c. A least-squares fit
of (a, b, c) on a sparse grid of ground pixels gives it for any camera pitch and roll (a braking car
pitches, a turning one rolls) without knowing the camera's pose or intrinsics.
"""

from __future__ import annotations

import numpy as np

from vtg_gym.render.frame import OBJECT


class HorizonEstimator:
    """Fits the horizon of ``height`` x ``width`` frames on a sparse grid of pixels.

    fallback_row: the horizon row used when too few ground pixels are in view (looking at a wall).
    """

    def __init__(self, height: int, width: int, fallback_row: float, stride: tuple[int, int] = (2, 4),
                 min_samples: int = 24):
        self.height, self.width = height, width
        self.fallback_row = float(fallback_row)
        self.min_samples = min_samples
        rows, cols = np.mgrid[0:height:stride[0], 0:width:stride[1]]
        self._idx = (rows * width + cols).ravel().astype(np.intp)
        # Coordinates relative to the image centre keep the normal equations well conditioned.
        self._row0, self._col0 = (height - 1) / 2.0, (width - 1) / 2.0
        rows = rows.ravel().astype(np.float64) - self._row0
        cols = cols.ravel().astype(np.float64) - self._col0
        self._design = np.stack([np.ones_like(rows), cols, rows], axis=1)  # (n, 3)
        # The six distinct products of the normal equations, per sample: 1, c, r, c^2, c r, r^2.
        self._products = np.stack([np.ones_like(rows), cols, rows, cols * cols, cols * rows, rows * rows], axis=1)

    def fit(self, depth_m: np.ndarray, surface: np.ndarray) -> tuple[float, float]:
        """(horizon row at the centre column, slope in rows per column). Rows are pixel-centre indices:
        row i lies below the horizon when i > horizon. Fallback: (``fallback_row``, 0)."""
        ground = surface.ravel()[self._idx] < OBJECT
        n = int(np.count_nonzero(ground))
        if n < self.min_samples:
            return self.fallback_row, 0.0
        w = ground.astype(np.float64)
        y = w / depth_m.ravel()[self._idx].astype(np.float64)
        s0, s1, s2, s3, s4, s5 = (float(v) for v in w @ self._products)
        r0, r1, r2 = (float(v) for v in y @ self._design)
        solved = _solve3(((s0, s1, s2), (s1, s3, s4), (s2, s4, s5)), (r0, r1, r2))
        if solved is None:
            return self.fallback_row, 0.0
        a, b, c = solved
        if not c > 1e-9:  # 1/depth must grow towards the bottom of the image
            return self.fallback_row, 0.0
        row = self._row0 - a / c  # where a + b col + c row = 0, at the centre column
        slope = -b / c
        if not np.isfinite(row) or abs(row) > 4 * self.height:
            return self.fallback_row, 0.0
        return float(row), float(slope)


def _solve3(m, r) -> tuple[float, float, float] | None:
    """Cramer's rule for a 3 x 3 system (None when singular): cheaper than ``numpy.linalg.solve``
    for one small system, and exactly the same on every call."""
    (a, b, c), (d, e, f), (g, h, i) = m
    co0, co1, co2 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * co0 + b * co1 + c * co2
    if abs(det) < 1e-12 * (abs(a) * abs(e) * abs(i) + 1e-300):
        return None
    x = (r[0] * co0 + b * (f * r[2] - r[1] * i) + c * (r[1] * h - e * r[2])) / det
    y = (a * (r[1] * i - f * r[2]) + r[0] * co1 + c * (d * r[2] - r[1] * g)) / det
    z = (a * (e * r[2] - r[1] * h) + b * (r[1] * g - d * r[2]) + r[0] * co2) / det
    return x, y, z
