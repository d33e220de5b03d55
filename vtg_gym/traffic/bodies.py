"""PyBullet bodies of the traffic: one static (mass 0) multibody per agent, moved kinematically.

Each body has one textured triangle mesh as its visual (coloured through a palette texture, as the
static scene is) and one box as its collision shape. Vehicles are drawn with a body, a cabin with
dark windows and a roof, wheels, head and tail lights (four models: sedan, hatchback, SUV, van);
people with legs, torso, arms, head and hair, in varied clothing, skin and hair colours. Bodies
outside the view wedge are hidden (alpha 0), which TinyRenderer skips; hidden ones far from the ego
are parked out of the way until they come into view or near.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from vtg_gym.bullet import pybullet as p

from vtg_gym.render.mesh import Palette, palette_texture

RGB = tuple[float, float, float]
PARK_XY = (-1.0e4, -1.0e4)  # where unused bodies wait

BODY_COLORS: tuple[RGB, ...] = (
    (0.92, 0.92, 0.90), (0.70, 0.72, 0.74), (0.10, 0.10, 0.12), (0.75, 0.10, 0.10), (0.13, 0.22, 0.48),
    (0.90, 0.75, 0.15), (0.15, 0.42, 0.22), (0.90, 0.45, 0.10), (0.45, 0.30, 0.20), (0.45, 0.65, 0.85),
)
GLASS: RGB = (0.14, 0.17, 0.22)
TYRE: RGB = (0.06, 0.06, 0.06)
HEADLIGHT: RGB = (0.97, 0.95, 0.80)
TAILLIGHT: RGB = (0.80, 0.05, 0.05)
SHIRTS: tuple[RGB, ...] = (
    (0.80, 0.15, 0.15), (0.15, 0.30, 0.75), (0.20, 0.60, 0.25), (0.95, 0.80, 0.20), (0.95, 0.95, 0.95),
    (0.12, 0.12, 0.12), (0.95, 0.50, 0.10), (0.50, 0.20, 0.60), (0.10, 0.55, 0.55), (0.95, 0.55, 0.70),
)
TROUSERS: tuple[RGB, ...] = ((0.15, 0.20, 0.40), (0.08, 0.08, 0.10), (0.45, 0.45, 0.48), (0.70, 0.62, 0.45),
                             (0.35, 0.22, 0.12))
SKINS: tuple[RGB, ...] = ((0.96, 0.80, 0.69), (0.87, 0.67, 0.52), (0.66, 0.46, 0.33), (0.42, 0.28, 0.20))
HAIR: tuple[RGB, ...] = ((0.08, 0.06, 0.05), (0.35, 0.22, 0.12), (0.85, 0.72, 0.40), (0.70, 0.70, 0.70))


@dataclass(frozen=True)
class VehicleModel:
    """Overall size [m] and the heights of a vehicle model's body and cabin [m]."""

    name: str
    length: float
    width: float
    height: float
    body_top: float  # top of the lower body
    cabin_rear: float  # cabin from this far behind the centre ...
    cabin_front: float  # ... to this far ahead


VEHICLE_MODELS: tuple[VehicleModel, ...] = (
    VehicleModel("sedan", 4.4, 1.80, 1.45, 0.95, 1.10, 0.95),
    VehicleModel("hatchback", 3.9, 1.75, 1.50, 0.95, 1.70, 0.75),
    VehicleModel("suv", 4.7, 1.90, 1.75, 1.10, 2.05, 1.05),
    VehicleModel("van", 4.9, 1.95, 2.10, 1.10, 2.45, 1.55),
)


class _MeshBuilder:
    """Boxes in a body's local frame (x forward, y left, z up), coloured through a palette."""

    def __init__(self, palette: Palette):
        self.palette = palette
        self.tris: list[np.ndarray] = []
        self.uvs: list[tuple[float, float]] = []

    def box(self, x0: float, x1: float, y0: float, y1: float, z0: float, z1: float, color: RGB,
            top: RGB | None = None, cap: bool = True) -> None:
        """An axis-aligned box without its bottom face (and without its top unless ``cap``)."""
        c = [np.array(v, dtype=float) for v in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))]
        lo = [np.array([q[0], q[1], z0]) for q in c]
        hi = [np.array([q[0], q[1], z1]) for q in c]
        for k in range(4):
            m = (k + 1) % 4
            self._quad(lo[k], lo[m], hi[m], hi[k], color)
        if cap:
            self._quad(hi[0], hi[1], hi[2], hi[3], top or color)

    def face_x(self, x: float, y0: float, y1: float, z0: float, z1: float, color: RGB) -> None:
        """A quad in the plane x = const, facing +x if x > 0 else -x (lights on the front and back)."""
        a, b = (y0, y1) if x > 0 else (y1, y0)
        self._quad(np.array([x, a, z0]), np.array([x, b, z0]), np.array([x, b, z1]), np.array([x, a, z1]), color)

    def _quad(self, a, b, c, d, color: RGB) -> None:
        uv = self.palette.uv(color)
        self.tris.extend([np.stack([a, b, c]), np.stack([a, c, d])])
        self.uvs.extend([uv] * 6)

    def arrays(self) -> tuple[list, list, list, list]:
        tris = np.stack(self.tris)
        normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        v = tris.reshape(-1, 3)
        n = np.repeat(normals, 3, axis=0)
        return v.tolist(), list(range(len(v))), [list(u) for u in self.uvs], n.tolist()


def vehicle_mesh(mb: _MeshBuilder, model: VehicleModel, color: RGB) -> None:
    """Body, cabin (dark windows, roof in the body colour), two axles of wheels showing on both
    sides, head and tail lights: about 50 triangles."""
    L, W, H = model.length, model.width, model.height
    hl, hw = L / 2, W / 2
    mb.box(-hl, hl, -hw, hw, 0.28, model.body_top, color)
    inset = 0.12
    mb.box(-model.cabin_rear, model.cabin_front, -hw + inset, hw - inset, model.body_top, H, GLASS, top=color)
    r = 0.32
    ax = hl - 0.85
    for x in (-ax, ax):
        mb.box(x - r, x + r, -hw - 0.02, hw + 0.02, 0.0, 0.30, TYRE, cap=False)
    zl = model.body_top - 0.25
    for side in (-1, 1):
        y = side * (hw - 0.32)
        mb.face_x(hl + 0.01, y - 0.17, y + 0.17, zl, zl + 0.14, HEADLIGHT)
        mb.face_x(-hl - 0.01, y - 0.17, y + 0.17, zl, zl + 0.14, TAILLIGHT)


def person_mesh(mb: _MeshBuilder, height: float, shirt: RGB, trousers: RGB, skin: RGB, hair: RGB) -> None:
    """A person in mid-stride (legs and arms apart, so that the side view reads as walking too), in
    six boxes (about 50 triangles): TinyRenderer pays for every triangle of every body in view."""
    k = height / 1.75
    hip, shoulder = 0.86 * k, 1.44 * k
    for side, stride in ((-1, 0.14), (1, -0.14)):
        y = side * 0.095
        mb.box(stride - 0.08, stride + 0.08, y - 0.075, y + 0.075, 0.0, hip, trousers, cap=False)
    mb.box(-0.13, 0.13, -0.21, 0.21, hip - 0.04 * k, shoulder, shirt)
    for side, swing in ((-1, -0.12), (1, 0.12)):
        y = side * 0.27
        mb.box(swing - 0.06, swing + 0.06, y - 0.055, y + 0.055, hip - 0.08 * k, shoulder, shirt, cap=False)
    mb.box(-0.11, 0.11, -0.095, 0.095, shoulder, shoulder + 0.27 * k, skin, top=hair)


@dataclass(frozen=True)
class AgentLook:
    """What one body looks like: its footprint [m] and height [m]."""

    length: float
    width: float
    height: float


class AgentBodies:
    """Bodies of ``n_vehicles`` vehicles then ``n_people`` people, with fixed looks drawn from ``seed``."""

    def __init__(self, client: int, n_vehicles: int, n_people: int, seed: int = 0):
        self.client = client
        rng = np.random.default_rng(seed)
        palette = Palette()
        meshes, looks = [], []
        for _ in range(n_vehicles):
            model = VEHICLE_MODELS[int(rng.integers(len(VEHICLE_MODELS)))]
            mb = _MeshBuilder(palette)
            vehicle_mesh(mb, model, BODY_COLORS[int(rng.integers(len(BODY_COLORS)))])
            meshes.append(mb.arrays())
            looks.append(AgentLook(model.length, model.width, model.height))
        for _ in range(n_people):
            h = float(rng.uniform(1.55, 1.90))
            mb = _MeshBuilder(palette)
            person_mesh(mb, h, SHIRTS[int(rng.integers(len(SHIRTS)))], TROUSERS[int(rng.integers(len(TROUSERS)))],
                        SKINS[int(rng.integers(len(SKINS)))], HAIR[int(rng.integers(len(HAIR)))])
            meshes.append(mb.arrays())
            looks.append(AgentLook(0.30, 0.50, h))
        self.looks = looks
        self.ids: list[int] = []
        tex = palette_texture(client, palette) if meshes else -1
        for k, ((v, idx, uv, nrm), look) in enumerate(zip(meshes, looks)):
            vs = p.createVisualShape(p.GEOM_MESH, vertices=v, indices=idx, uvs=uv, normals=nrm, physicsClientId=client)
            z0 = 0.15 if k < n_vehicles else 0.02
            half_h = (look.height - z0) / 2
            col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[look.length / 2, look.width / 2, half_h],
                                         collisionFramePosition=[0, 0, z0 + half_h], physicsClientId=client)
            body = p.createMultiBody(0, col, vs, basePosition=[PARK_XY[0] - 10 * k, PARK_XY[1], 0],
                                     useMaximalCoordinates=True, physicsClientId=client)
            p.changeVisualShape(body, -1, textureUniqueId=tex, rgbaColor=[1, 1, 1, 0], physicsClientId=client)
            self.ids.append(body)
        n = len(self.ids)
        self.visible = np.zeros(n, dtype=bool)
        self._placed_xy = np.full((n, 2), np.nan)
        self._placed_yaw = np.zeros(n)

    def __len__(self) -> int:
        return len(self.ids)

    def sync(self, xy: np.ndarray, yaw: np.ndarray, show: np.ndarray, near: np.ndarray) -> None:
        """Move the bodies that are shown or near to (xy, yaw) if they moved, park the others (a
        stale body must never stand where the ego may drive), and show/hide as asked."""
        c = self.client
        need = show | near
        moved = need & ((np.abs(self._placed_xy - xy).max(axis=1) > 1e-4) | (np.abs(self._placed_yaw - yaw) > 1e-4)
                        | np.isnan(self._placed_xy[:, 0]))
        for k in np.flatnonzero(moved):
            half = 0.5 * float(yaw[k])
            p.resetBasePositionAndOrientation(self.ids[k], [float(xy[k, 0]), float(xy[k, 1]), 0.0],
                                              [0.0, 0.0, math.sin(half), math.cos(half)], physicsClientId=c)
        self._placed_xy[moved] = xy[moved]
        self._placed_yaw[moved] = yaw[moved]
        for k in np.flatnonzero(~need & ~np.isnan(self._placed_xy[:, 0])):
            self._park_one(int(k))
        show = show & need
        for k in np.flatnonzero(show != self.visible):
            p.changeVisualShape(self.ids[k], -1, rgbaColor=[1, 1, 1, 1.0 if show[k] else 0.0], physicsClientId=c)
        self.visible = show.copy()

    def _park_one(self, k: int) -> None:
        p.resetBasePositionAndOrientation(self.ids[k], [PARK_XY[0] - 10 * k, PARK_XY[1], 0.0], [0, 0, 0, 1],
                                          physicsClientId=self.client)
        self._placed_xy[k] = np.nan

    def park(self) -> None:
        """Move every body out of the way and hide it; the next ``sync`` brings the used ones back."""
        for k, body in enumerate(self.ids):
            self._park_one(k)
            if self.visible[k]:
                p.changeVisualShape(body, -1, rgbaColor=[1, 1, 1, 0], physicsClientId=self.client)
        self.visible[:] = False

    def remove(self) -> None:
        for body in self.ids:
            try:
                p.removeBody(body, physicsClientId=self.client)
            except p.error:
                pass
        self.ids = []
