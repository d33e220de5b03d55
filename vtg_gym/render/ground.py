"""The ground (roads, markings, sidewalks, lots) drawn by ray casting onto a top-down raster.

The ground is flat (z = 0), so every camera pixel whose ray points down and that no 3D object
covered sees the ground point where its ray meets z = 0. Casting those rays in numpy and looking up
a pre-rasterised map of the town is much cheaper than rasterising ground triangles with TinyRenderer,
whose cost grows with the screen area of every triangle. The map has three levels of detail
(``RESOLUTIONS_M``), picked per pixel by its footprint, so the far field does not shimmer. Kerb faces,
props, buildings and vehicles are real 3D geometry and occlude the ground correctly: everything stands
on z >= 0, so a ray meets it before it meets the ground.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from PIL import Image, ImageDraw

from vtg_gym.town import Town
from vtg_gym.town.markings import marking_polygons

RESOLUTIONS_M = (0.1, 0.4, 1.6)

#: Surface classes of the ground map (the weather uses them: a wet road reflects, lots do not).
LOT, ROAD, SIDEWALK, MARKING = 0, 1, 2, 3


class GroundMap:
    """Ground colours (uint8 RGB) and surface classes per level; level k has ``RESOLUTIONS_M[k]``
    metres per pixel. All levels are also kept flattened end to end, so a lookup is one gather."""

    def __init__(self, x0: float, y0: float, colors: list[np.ndarray], classes: list[np.ndarray]):
        self.x0, self.y0 = x0, y0
        # Texels packed as R, G, B, class bytes in one uint32: a lookup is a single gather.
        packed = [np.concatenate([c, k[..., None]], axis=-1).reshape(-1, 4) for c, k in zip(colors, classes)]
        self._texels = np.ascontiguousarray(np.concatenate(packed)).view(np.uint32).reshape(-1)
        sizes = [k.size for k in classes]
        offset = np.concatenate([[0], np.cumsum(sizes)[:-1]])
        as_bytes = self._texels.view(np.uint8).reshape(-1, 4)
        # Per-level images as views of the packed array (no second copy).
        self.colors = tuple(as_bytes[o:o + n, :3].reshape(c.shape) for o, n, c in zip(offset, sizes, colors))
        self.classes = tuple(as_bytes[o:o + n, 3].reshape(k.shape) for o, n, k in zip(offset, sizes, classes))
        # Per-level constants, indexed by level: offset, width, height, 1 / resolution.
        self._offset = offset.astype(np.int64)
        self._w = np.array([k.shape[1] for k in classes], np.int64)
        self._h = np.array([k.shape[0] for k in classes], np.int64)
        self._inv_res = 1.0 / np.array(RESOLUTIONS_M)

    def lookup(self, x: np.ndarray, y: np.ndarray, level: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Colour (n, 3) uint8 and class (n,) of ground points, each at its level of detail."""
        texels = self.texels(x, y, level).view(np.uint8).reshape(-1, 4)
        return texels[:, :3], texels[:, 3]

    def texels(self, x: np.ndarray, y: np.ndarray, level: np.ndarray) -> np.ndarray:
        """Packed texels (uint32: R, G, B, class bytes) of ground points at their levels."""
        inv = self._inv_res[level]
        w = self._w[level]
        col = np.clip(((x - self.x0) * inv).astype(np.int64), 0, w - 1)
        row = np.clip(((y - self.y0) * inv).astype(np.int64), 0, self._h[level] - 1)
        return self._texels[self._offset[level] + row * w + col]


@lru_cache(maxsize=4)
def ground_map(town: Town) -> GroundMap:
    """Rasterise a town's ground (built once per town per process)."""

    layout, style = town.layout, town.spec.style
    x0, y0, x1, y1 = layout.bounds
    res = RESOLUTIONS_M[0]
    w, h = int(math.ceil((x1 - x0) / res)), int(math.ceil((y1 - y0) / res))
    color = np.empty((h, w, 3), np.uint8)
    color[:] = _rgb(style.lot_color)
    klass = np.full((h, w), LOT, np.uint8)

    def to_px(ring):
        return [((px - x0) / res, (py - y0) / res) for px, py in ring]

    for geom, rgb, k in ((layout.road_area, style.road_color, ROAD), (layout.sidewalk_area, style.sidewalk_color, SIDEWALK)):
        mask = Image.new("L", (w, h), 0)
        draw = ImageDraw.Draw(mask)
        for poly in getattr(geom, "geoms", [geom]):
            draw.polygon(to_px(poly.exterior.coords), fill=1)
            for ring in poly.interiors:
                draw.polygon(to_px(ring.coords), fill=0)
        m = np.asarray(mask, dtype=bool)
        color[m] = _rgb(rgb)
        klass[m] = k
    # Markings have no holes: draw them straight onto the maps.
    color_img, klass_img = Image.fromarray(color), Image.fromarray(klass)
    dc, dk = ImageDraw.Draw(color_img), ImageDraw.Draw(klass_img)
    for poly, rgb in marking_polygons(town):
        pts = to_px(poly.exterior.coords)
        dc.polygon(pts, fill=_rgb(rgb))
        dk.polygon(pts, fill=MARKING)
    color, klass = np.asarray(color_img), np.asarray(klass_img)
    colors, classes = [color], [klass]
    for k in range(1, len(RESOLUTIONS_M)):
        f = int(round(RESOLUTIONS_M[k] / RESOLUTIONS_M[k - 1]))
        c, m = colors[-1], classes[-1]
        hh, ww = c.shape[0] // f * f, c.shape[1] // f * f
        colors.append(c[:hh, :ww].reshape(hh // f, f, ww // f, f, 3).mean(axis=(1, 3)).astype(np.uint8))
        classes.append(m[:hh:f, :ww:f].copy())
    return GroundMap(x0, y0, colors, classes)


def _rgb(c) -> tuple[int, int, int]:
    return tuple(int(round(255 * v)) for v in c)


class GroundCaster:
    """Casts the camera's pixel rays onto the ground map. Pixel centres match TinyRenderer's."""

    def __init__(self, ground: GroundMap, height: int, width: int, fov_deg: float, far_m: float):
        self.ground = ground
        self.far_m = far_m
        self.fx = (width / 2) / math.tan(math.radians(fov_deg) / 2)
        # Use a coarser level once a pixel covers more than two cells of the finer one.
        self._level_edges = np.array(RESOLUTIONS_M[1:]) / 2
        u = (np.arange(width) + 0.5 - width / 2) / self.fx
        v = (np.arange(height) + 0.5 - height / 2) / self.fx
        uu, vv = np.meshgrid(u, v)  # camera right and down, per unit of forward
        self._u, self._v = uu.ravel(), vv.ravel()
        # A pixel's ground footprint is t * (1 + u^2 + v^2) / (fx * |dz|) for ray depth t.
        self._q = (1.0 + self._u ** 2 + self._v ** 2) / self.fx

    def cast(self, eye: np.ndarray, forward: np.ndarray, up: np.ndarray, empty: np.ndarray,
             shade: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """For the pixels ``empty`` (nothing drawn) whose ray meets the ground within ``far_m``:
        return (flat pixel indices (n,), rgb uint8 (n, 3) shaded by ``shade`` (3,), depth along the
        optical axis (n,), surface class (n,))."""
        right = np.cross(forward, up)
        dz = forward[2] + self._u * right[2] - self._v * up[2]
        with np.errstate(divide="ignore"):
            t = -eye[2] / dz  # ray depth along the optical axis where it meets z = 0
        idx = np.flatnonzero(empty.ravel() & (dz < -1e-6) & (t < self.far_m))
        t, u, v, dz = t[idx], self._u[idx], self._v[idx], dz[idx]
        x = eye[0] + t * (forward[0] + u * right[0] - v * up[0])
        y = eye[1] + t * (forward[1] + u * right[1] - v * up[1])
        level = np.searchsorted(self._level_edges, t * self._q[idx] / -dz)
        texels = self.ground.texels(x, y, level).view(np.uint8).reshape(-1, 4)
        lut = self._shade_lut(tuple(float(c) for c in shade))
        shaded = np.stack([lut[c][texels[:, c]] for c in range(3)], axis=1)
        return idx, shaded, t.astype(np.float32), texels[:, 3]

    @staticmethod
    @lru_cache(maxsize=16)
    def _shade_lut(shade: tuple[float, float, float]) -> tuple[np.ndarray, ...]:
        """Per channel, the shaded value of each of the 256 input values (a gather beats float maths)."""
        v = np.arange(256, dtype=np.float64)
        return tuple(np.minimum(np.round(v * g), 255).astype(np.uint8) for g in shade)
