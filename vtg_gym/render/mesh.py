"""Triangle meshes for TinyRenderer: static geometry merged into a few bodies, coloured through a
palette texture (PyBullet meshes take one colour per shape, so each triangle's UVs point at the
palette cell of its colour), and split into square tiles that can be hidden when out of view."""

from __future__ import annotations

import hashlib
import math
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from vtg_gym.bullet import pybullet as p
from PIL import Image

RGB = tuple[float, float, float]

PALETTE_CELLS = 16  # 16 x 16 colours
CELL_PX = 16  # pixels per palette cell: wide enough that interpolated UVs stay inside it


class Palette:
    """Maps RGB colours (0..1) to cells of a texture."""

    def __init__(self) -> None:
        self._index: dict[tuple[int, int, int], int] = {}

    def uv(self, rgb: RGB) -> tuple[float, float]:
        key = tuple(int(round(255 * min(max(c, 0.0), 1.0))) for c in rgb)
        if key not in self._index:
            if len(self._index) >= PALETTE_CELLS ** 2:
                raise ValueError(f"palette full: more than {PALETTE_CELLS ** 2} distinct colours")
            self._index[key] = len(self._index)
        i = self._index[key]
        col, row = i % PALETTE_CELLS, i // PALETTE_CELLS
        # TinyRenderer samples v from the bottom of the image.
        return (col + 0.5) / PALETTE_CELLS, 1.0 - (row + 0.5) / PALETTE_CELLS

    def image(self) -> np.ndarray:
        img = np.zeros((PALETTE_CELLS, PALETTE_CELLS, 3), dtype=np.uint8)
        for rgb, i in self._index.items():
            img[i // PALETTE_CELLS, i % PALETTE_CELLS] = rgb
        return np.repeat(np.repeat(img, CELL_PX, axis=0), CELL_PX, axis=1)


@dataclass
class Mesh:
    """Accumulates triangles; every three consecutive vertices form one triangle, counter-clockwise
    when seen from the side its normal points to (TinyRenderer culls back faces)."""

    vertices: list[np.ndarray] = field(default_factory=list)
    normals: list[np.ndarray] = field(default_factory=list)
    uvs: list[tuple[float, float]] = field(default_factory=list)

    def add(self, tris: np.ndarray, normals: np.ndarray, uv: tuple[float, float]) -> None:
        self.vertices.append(np.asarray(tris, dtype=float).reshape(-1, 3))
        self.normals.append(np.asarray(normals, dtype=float).reshape(-1, 3))
        self.uvs.extend([uv] * (len(self.vertices[-1])))

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        v = np.concatenate(self.vertices) if self.vertices else np.zeros((0, 3))
        n = np.concatenate(self.normals) if self.normals else np.zeros((0, 3))
        return v, n, np.asarray(self.uvs, dtype=float).reshape(-1, 2), np.arange(len(v), dtype=np.int32)


class TiledMeshBuilder:
    """Builds the static scene's meshes, one per ``tile_m`` x ``tile_m`` square of the ground."""

    def __init__(self, bounds: tuple[float, float, float, float], tile_m: float, palette: Palette):
        self.x0, self.y0, x1, y1 = bounds
        self.tile_m = tile_m
        self.nx = max(1, math.ceil((x1 - self.x0) / tile_m))
        self.ny = max(1, math.ceil((y1 - self.y0) / tile_m))
        self.palette = palette
        self.tiles: dict[tuple[int, int], Mesh] = {}

    def tile_of(self, x: float, y: float) -> tuple[int, int]:
        i = min(max(int((x - self.x0) // self.tile_m), 0), self.nx - 1)
        j = min(max(int((y - self.y0) // self.tile_m), 0), self.ny - 1)
        return i, j

    def tile_bounds(self, key: tuple[int, int]) -> tuple[float, float, float, float]:
        i, j = key
        x, y = self.x0 + i * self.tile_m, self.y0 + j * self.tile_m
        return x, y, x + self.tile_m, y + self.tile_m

    # -- primitives -----------------------------------------------------------------------------
    def add_triangles(self, tris: np.ndarray, color: RGB) -> None:
        """Triangles (n, 3, 3) in one colour, each placed in the tile of its centroid; flat normals."""
        tris = np.asarray(tris, dtype=float).reshape(-1, 3, 3)
        if len(tris) == 0:
            return
        normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        uv = self.palette.uv(color)
        cent = tris.mean(axis=1)
        keys = [self.tile_of(x, y) for x, y in cent[:, :2]]
        for key in set(keys):
            sel = np.array([k == key for k in keys])
            self.tiles.setdefault(key, Mesh()).add(tris[sel], np.repeat(normals[sel], 3, axis=0), uv)

    def add_quad(self, a, b, c, d, color: RGB) -> None:
        """A planar quad a-b-c-d, counter-clockwise seen from its front."""
        a, b, c, d = (np.asarray(p, dtype=float) for p in (a, b, c, d))
        self.add_triangles(np.stack([np.stack([a, b, c]), np.stack([a, c, d])]), color)

    def add_box(self, centre_xy, z0: float, size, yaw: float, color: RGB, top_color: RGB | None = None,
                skip_bottom: bool = True) -> None:
        """An oriented box: footprint centre ``centre_xy``, from height ``z0`` up by size[2]."""
        cx, cy = centre_xy
        lx, ly, h = size
        c, s = math.cos(yaw), math.sin(yaw)
        ux, uy = np.array([c, s]) * lx / 2, np.array([-s, c]) * ly / 2
        corners = [np.array([cx, cy]) + sx * ux + sy * uy for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        lo = [np.array([p[0], p[1], z0]) for p in corners]
        hi = [np.array([p[0], p[1], z0 + h]) for p in corners]
        for k in range(4):
            m = (k + 1) % 4
            self.add_quad(lo[k], lo[m], hi[m], hi[k], color)
        self.add_quad(hi[0], hi[1], hi[2], hi[3], top_color or color)
        if not skip_bottom:
            self.add_quad(lo[3], lo[2], lo[1], lo[0], color)

    def add_wall_along(self, coords: np.ndarray, z0: float, z1: float, color: RGB, piece_m: float = 4.0) -> None:
        """Vertical faces along a polyline, facing its left side (for kerbs: road on the left), in
        pieces of at most ``piece_m``: TinyRenderer pays for each triangle's screen bounding box, so
        long slivers are slow."""
        coords = _subdivide(np.asarray(coords, dtype=float), piece_m)
        for a, b in zip(coords[:-1], coords[1:]):
            if np.linalg.norm(b - a) < 1e-6:
                continue
            self.add_quad([b[0], b[1], z0], [a[0], a[1], z0], [a[0], a[1], z1], [b[0], b[1], z1], color)


def _subdivide(coords: np.ndarray, piece_m: float) -> np.ndarray:
    """Insert points so that no segment of a polyline is longer than ``piece_m``."""
    out = [coords[0]]
    for a, b in zip(coords[:-1], coords[1:]):
        n = max(1, int(math.ceil(np.linalg.norm(b - a) / piece_m)))
        out.extend(a + (b - a) * (k / n) for k in range(1, n + 1))
    return np.asarray(out)


def palette_texture(client: int, palette: Palette) -> int:
    """Load the palette as a PyBullet texture (written once to a content-addressed temp file)."""
    img = palette.image()
    digest = hashlib.sha1(img.tobytes()).hexdigest()[:16]
    path = Path(tempfile.gettempdir()) / "vtg_gym" / f"palette_{digest}.png"
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{np.random.default_rng().integers(1 << 30)}.tmp.png")
        Image.fromarray(img).save(tmp)
        tmp.replace(path)
    return p.loadTexture(str(path), physicsClientId=client)
