"""Rain seen by the camera: a layer of falling streaks and droplets on the lens.

Everything random is drawn once, in the constructor, from ``seed`` (a ``numpy.random.Generator``
seeded with it, nothing global), at the camera's resolution:

* the streak layer is an opacity map that tiles the image periodically; each frame shows it shifted
  down (and sideways, along the streaks' slant) by a whole number of pixels derived from the frame
  index, so streaks fall while every image stays bit-reproducible;
* each droplet is a precomputed list of pixels, the pixel each one refracts (the scene around the
  droplet, inverted and magnified, as a small lens does), an opacity, a darker rim and a highlight.

Per frame that is one blend with the streak map and one gather over the droplet pixels.
"""

from __future__ import annotations

import math

import numpy as np
from PIL import Image, ImageDraw

from vtg_gym.weather.presets import Rain

_SUPERSAMPLE = 4


class LensRain:
    """Streaks and droplets of ``rain`` for planar float32 images (3, height, width)."""

    def __init__(self, rain: Rain, height: int, width: int, seed: int):
        self.rain = rain
        self.height, self.width = height, width
        rng = np.random.default_rng(seed)
        self.enabled = rain.streaks > 0 or rain.droplets > 0
        self._streaks = None
        if rain.streaks > 0:
            tile = self._streak_tile(rng)
            self._streaks = np.tile(tile, (2, 2))  # any H x W window of it is a wrapped shift
            self._color = (255.0 * np.asarray(rain.streak_color, np.float32))[:, None, None]
            fall = rain.fall_per_frame * height
            self._step = (int(round(fall)), int(round(fall * math.tan(math.radians(rain.streak_angle_deg)))))
        self._drops = self._droplets(rng) if rain.droplets > 0 else None

    # -- precomputation ------------------------------------------------------------------------
    def _streak_tile(self, rng: np.random.Generator) -> np.ndarray:
        """An H x W opacity map of streaks that wraps around both edges."""
        r, h, w, ss = self.rain, self.height, self.width, _SUPERSAMPLE
        canvas = Image.new("L", (w * ss, h * ss), 0)
        draw = ImageDraw.Draw(canvas)
        n = r.streaks
        x0 = rng.uniform(0, w, n)
        y0 = rng.uniform(0, h, n)
        length = rng.uniform(r.streak_length[0], r.streak_length[1], n) * h
        angle = np.radians(r.streak_angle_deg + rng.normal(0.0, 2.0, n))
        opacity = rng.uniform(r.streak_opacity[0], r.streak_opacity[1], n)
        width_px = max(ss, int(round(r.streak_width * h * ss)))  # at least one output pixel
        segments = 4  # faint tail to bright head
        pad = width_px / ss + 1.0
        for i in range(n):
            dx, dy = math.sin(angle[i]) * length[i], math.cos(angle[i]) * length[i]
            # The copies shifted by a whole tile that overlap the tile: the streak wraps around.
            x_lo, x_hi = min(x0[i], x0[i] + dx), max(x0[i], x0[i] + dx)
            xs = [ox for ox in (-w, 0, w) if x_lo + ox - pad < w and x_hi + ox + pad > 0]
            ys = [oy for oy in (-h, 0, h) if y0[i] + oy - pad < h and y0[i] + dy + oy + pad > 0]
            for k in range(segments):
                a0, a1 = k / segments, (k + 1) / segments
                value = int(round(255 * opacity[i] * (0.35 + 0.65 * a1)))
                for ox in xs:
                    for oy in ys:
                        p0 = ((x0[i] + ox + a0 * dx) * ss, (y0[i] + oy + a0 * dy) * ss)
                        p1 = ((x0[i] + ox + a1 * dx) * ss, (y0[i] + oy + a1 * dy) * ss)
                        draw.line([p0, p1], fill=value, width=width_px)
        small = canvas.resize((w, h), Image.BOX)
        return np.asarray(small, np.float32) / 255.0

    def _droplets(self, rng: np.random.Generator):
        """Flat pixel indices of the droplets, the two pixels each refracts, opacity, shade, highlight."""
        r, h, w = self.rain, self.height, self.width
        n = r.droplets
        cx = rng.uniform(0, w, n)
        cy = rng.uniform(0, h, n)
        rad = np.maximum(rng.uniform(r.droplet_radius[0], r.droplet_radius[1], n) * h, 1.5)
        squash = rng.uniform(0.8, 1.0, n)  # slightly taller than wide, as they start to run
        src = np.full(h * w, -1, np.int64)
        src2 = np.zeros(h * w, np.int64)
        alpha = np.zeros(h * w, np.float32)
        shade = np.ones(h * w, np.float32)
        light = np.zeros(h * w, np.float32)
        mag = r.droplet_magnification
        for i in range(n):
            x_lo, x_hi = max(0, int(cx[i] - rad[i]) - 1), min(w, int(cx[i] + rad[i]) + 2)
            y_lo, y_hi = max(0, int(cy[i] - rad[i] / squash[i]) - 1), min(h, int(cy[i] + rad[i] / squash[i]) + 2)
            if x_lo >= x_hi or y_lo >= y_hi:
                continue
            yy, xx = np.mgrid[y_lo:y_hi, x_lo:x_hi]
            dx, dy = xx + 0.5 - cx[i], (yy + 0.5 - cy[i]) * squash[i]
            rho = np.sqrt(dx * dx + dy * dy) / rad[i]
            inside = rho < 1.0
            if not inside.any():
                continue
            dx, dy, rho, xx, yy = dx[inside], dy[inside], rho[inside], xx[inside], yy[inside]
            sx = np.clip(np.round(cx[i] - mag * dx), 0, w - 1).astype(np.int64)
            sy = np.clip(np.round(cy[i] - mag * dy / squash[i]), 0, h - 1).astype(np.int64)
            flat = yy * w + xx
            src[flat] = sy * w + sx
            src2[flat] = np.clip(sy + 1, 0, h - 1) * w + np.clip(sx + 1, 0, w - 1)  # a cheap 2-tap blur
            alpha[flat] = r.droplet_opacity * np.clip((1.0 - rho) / 0.3, 0.0, 1.0)
            shade[flat] = 1.05 - 0.25 * rho ** 3
            hx, hy = dx / rad[i] + 0.35, dy / rad[i] + 0.4
            light[flat] = 45.0 * np.exp(-(hx * hx + hy * hy) / 0.04)
        dst = np.flatnonzero(src >= 0)
        return dst, src[dst], src2[dst], alpha[dst], shade[dst], light[dst]

    # -- per frame -----------------------------------------------------------------------------
    def streak_alpha(self, frame_index: int) -> np.ndarray | None:
        """The streak opacity map (H, W) of frame ``frame_index`` (a view; None without streaks)."""
        if self._streaks is None:
            return None
        h, w = self.height, self.width
        oy = (-frame_index * self._step[0]) % h
        ox = (-frame_index * self._step[1]) % w
        return self._streaks[oy:oy + h, ox:ox + w]

    def apply(self, img: np.ndarray, frame_index: int) -> np.ndarray:
        """Blend the streaks of ``frame_index`` into ``img`` (3, H, W), then the droplets; in place."""
        a = self.streak_alpha(frame_index)
        if a is not None:
            img += (self._color - img) * a
        if self._drops is not None:
            dst, src, src2, alpha, shade, light = self._drops
            flat = img.reshape(3, -1)
            behind = np.take(flat, dst, axis=1)
            seen = (np.take(flat, src, axis=1) + np.take(flat, src2, axis=1)) * (0.5 * shade) + light
            flat[:, dst] = behind + (seen - behind) * alpha
        return img
