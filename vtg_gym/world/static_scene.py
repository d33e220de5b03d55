"""The town in a PyBullet client: merged visual meshes per tile, solid props, and the ground.

Static bodies are created with ``useMaximalCoordinates=True`` (they step faster). Visual tiles outside
the camera's view wedge are hidden (alpha 0), which TinyRenderer skips entirely: it has no culling of
its own and pays for every triangle in the scene.
"""

from __future__ import annotations

import numpy as np
from vtg_gym.bullet import pybullet as p

from vtg_gym.geometry import yaw_to_quaternion
from vtg_gym.render.mesh import Palette, palette_texture
from vtg_gym.town import Town
from vtg_gym.town.scenery import PROP_KINDS
from vtg_gym.world.town_meshes import TILE_M, build_town_meshes

GROUND_FRICTION = 1.0


class StaticScene:
    """Bodies of one town in one client. ``static_bodies`` are the ids a collision is classed ``static`` for."""

    def __init__(self, client: int, town: Town):
        self.client = client
        self.town = town
        palette = Palette()
        meshes = build_town_meshes(town, palette)
        tex = palette_texture(client, palette)
        self.tile_ids: list[int] = []
        bounds = []
        for key, mesh in sorted(meshes.tiles.items()):
            v, n, uv, idx = mesh.arrays()
            if len(v) == 0:
                continue
            vs = p.createVisualShape(p.GEOM_MESH, vertices=v.tolist(), indices=idx.tolist(), uvs=uv.tolist(),
                                     normals=n.tolist(), physicsClientId=client)
            body = p.createMultiBody(0, -1, vs, useMaximalCoordinates=True, physicsClientId=client)
            p.changeVisualShape(body, -1, textureUniqueId=tex, rgbaColor=[1, 1, 1, 1], physicsClientId=client)
            self.tile_ids.append(body)
            bounds.append(meshes.tile_bounds(key))
        self.tile_bounds = np.array(bounds, dtype=float)  # (n, 4): x0, y0, x1, y1
        self._visible = np.ones(len(self.tile_ids), dtype=bool)
        ground = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=client)
        self.ground = p.createMultiBody(0, ground, -1, useMaximalCoordinates=True, physicsClientId=client)
        p.changeDynamics(self.ground, -1, lateralFriction=GROUND_FRICTION, physicsClientId=client)
        self.solid_ids = self._create_solids()
        # TinyRenderer draws the collision shapes of bodies that have no visual shape: hide them (the
        # visual tiles already show the props), or every prop and the ground plane is drawn twice.
        for body in [self.ground] + self.solid_ids:
            p.changeVisualShape(body, -1, rgbaColor=[1, 1, 1, 0], physicsClientId=client)

    @property
    def static_bodies(self) -> set[int]:
        return set(self.solid_ids)

    def _create_solids(self) -> list[int]:
        """One compound collision body per tile holding the footprints of its solid props."""
        groups: dict[tuple[int, int], list] = {}
        for prop in self.town.props:
            if prop.kind not in PROP_KINDS:  # every prop is solid: one of no known kind would be drawn, not felt
                raise ValueError(f"prop kind {prop.kind!r} is not one of {PROP_KINDS}")
            key = (int(prop.position[0] // TILE_M), int(prop.position[1] // TILE_M))
            groups.setdefault(key, []).append(prop)
        ids = []
        for key in sorted(groups):
            props = groups[key]
            # Trees and lamps are solid up to their trunk/pole; buildings and fences as drawn.
            shape = p.createCollisionShapeArray(
                shapeTypes=[p.GEOM_BOX] * len(props),
                halfExtents=[[q.size[0] / 2, q.size[1] / 2, q.size[2] / 2] for q in props],
                collisionFramePositions=[[q.position[0], q.position[1], q.size[2] / 2] for q in props],
                collisionFrameOrientations=[yaw_to_quaternion(q.yaw) for q in props],
                physicsClientId=self.client)
            ids.append(p.createMultiBody(0, shape, -1, useMaximalCoordinates=True, physicsClientId=self.client))
        return ids

    def update_visibility(self, eye_xy: np.ndarray, yaw: float, half_fov: float, far: float) -> int:
        """Show only the tiles that intersect the camera's view wedge; returns how many are shown."""
        visible = wedge_hits_boxes(np.asarray(eye_xy, dtype=float), yaw, half_fov, far, self.tile_bounds)
        changed = np.flatnonzero(visible != self._visible)
        for k in changed:
            alpha = 1.0 if visible[k] else 0.0
            p.changeVisualShape(self.tile_ids[k], -1, rgbaColor=[1, 1, 1, alpha], physicsClientId=self.client)
        self._visible = visible
        return int(visible.sum())


def wedge_hits_boxes(eye: np.ndarray, yaw: float, half_fov: float, far: float, boxes: np.ndarray) -> np.ndarray:
    """Which axis-aligned boxes (n, 4) intersect the triangle-like view wedge (separating axes)."""
    half_fov = min(half_fov, np.radians(80.0))
    reach = far / np.cos(half_fov)
    pts = [eye, eye + reach * np.array([np.cos(yaw + half_fov), np.sin(yaw + half_fov)]),
           eye + reach * np.array([np.cos(yaw - half_fov), np.sin(yaw - half_fov)])]
    wedge = np.stack(pts)  # (3, 2)
    lo, hi = boxes[:, :2], boxes[:, 2:]
    hit = (wedge[:, 0].max() >= lo[:, 0]) & (wedge[:, 0].min() <= hi[:, 0])
    hit &= (wedge[:, 1].max() >= lo[:, 1]) & (wedge[:, 1].min() <= hi[:, 1])
    corners = np.stack([lo, np.stack([hi[:, 0], lo[:, 1]], 1), hi, np.stack([lo[:, 0], hi[:, 1]], 1)], axis=1)
    for k in range(3):
        a, b = wedge[k], wedge[(k + 1) % 3]
        normal = np.array([b[1] - a[1], a[0] - b[0]])
        w_proj = wedge @ normal
        c_proj = corners @ normal  # (n, 4)
        hit &= (c_proj.max(axis=1) >= w_proj.min()) & (c_proj.min(axis=1) <= w_proj.max())
    return hit
