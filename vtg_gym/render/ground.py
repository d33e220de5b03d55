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

RESOLUTIONS_M = (0.1, 0.4, 1.6)

#: Surface classes of the ground map (the weather uses them: a wet road reflects, lots do not).
LOT, ROAD, SIDEWALK, MARKING = 0, 1, 2, 3


class GroundMap:
    """Ground colours (uint8 RGB) and surface classes per level; level k has ``RESOLUTIONS_M[k]``
    metres per pixel. All levels are also kept flattened end to end, so a lookup is one gather."""

    def __init__(self, x0: float, y0: float, colors: list[np.ndarray], classes: list[np.ndarray]):
        self.x0, self.y0 = x0, y0
        self._flat_rgb = np.concatenate([c.reshape(-1, 3) for c in colors])
        self._flat_cls = np.concatenate([c.reshape(-1) for c in classes])
        sizes = [c.shape[0] * c.shape[1] for c in classes]
        self._offset = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        # Per-level images as views of the flat arrays (no second copy).
        self.colors = tuple(self._flat_rgb[o:o + n].reshape(c.shape) for o, n, c in zip(self._offset, sizes, colors))
        self.classes = tuple(self._flat_cls[o:o + n].reshape(c.shape) for o, n, c in zip(self._offset, sizes, classes))
        self._h = np.array([c.shape[0] for c in classes], np.int64)
        self._w = np.array([c.shape[1] for c in classes], np.int64)
        self._inv_res = 1.0 / np.array(RESOLUTIONS_M)

    def lookup(self, x: np.ndarray, y: np.ndarray, level: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Colour (n, 3) uint8 and class (n,) of ground points, each at its level of detail."""
        inv = self._inv_res[level]
        col = np.clip(((x - self.x0) * inv).astype(np.int64), 0, self._w[level] - 1)
        row = np.clip(((y - self.y0) * inv).astype(np.int64), 0, self._h[level] - 1)
        idx = self._offset[level] + row * self._w[level] + col
        return self._flat_rgb[idx], self._flat_cls[idx]


@lru_cache(maxsize=4)
def ground_map(town: Town) -> GroundMap:
    """Rasterise a town's ground (built once per town per process)."""
    from vtg_gym.world.town_meshes import marking_polygons  # local: avoids an import cycle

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
        self._u, self._v = np.meshgrid(u.astype(np.float64), v.astype(np.float64))  # right, down

    def cast(self, eye: np.ndarray, forward: np.ndarray, up: np.ndarray, empty: np.ndarray,
             shade: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """For the pixels ``empty`` (nothing drawn) whose ray meets the ground within ``far_m``:
        return (mask, rgb uint8 (n, 3) already shaded by ``shade`` (3,), depth along the optical
        axis (n,), surface class (n,))."""
        right = np.cross(forward, up)
        u, v = self._u[empty], self._v[empty]
        dz = forward[2] + u * right[2] - v * up[2]
        t = np.where(dz < -1e-6, -eye[2] / np.minimum(dz, -1e-6), np.inf)  # depth along the optical axis
        hit = t < self.far_m
        t = t[hit]
        u, v, dz = u[hit], v[hit], dz[hit]
        x = eye[0] + t * (forward[0] + u * right[0] - v * up[0])
        y = eye[1] + t * (forward[1] + u * right[1] - v * up[1])
        # Footprint of one pixel on the ground, stretched at grazing angles.
        ray_len = t * np.sqrt(1.0 + u * u + v * v)
        footprint = ray_len / self.fx * np.sqrt(1.0 + u * u + v * v) / np.maximum(-dz, 0.05)
        level = np.searchsorted(self._level_edges, footprint).astype(np.int8)
        rgb, cls = self.ground.lookup(x, y, level)
        mask = np.zeros(empty.shape, bool)
        idx = np.flatnonzero(empty)[hit]
        mask.flat[idx] = True
        shaded = np.clip(rgb.astype(np.float32) * shade, 0, 255).astype(np.uint8)
        return mask, shaded, t.astype(np.float32), cls
