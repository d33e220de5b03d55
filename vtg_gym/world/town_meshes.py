"""The town's static 3D look as triangle meshes: kerb faces and props. The flat ground (lots, roads,
sidewalks, markings) is ray-cast from a raster instead (``vtg_gym.render.ground``), its markings from
``vtg_gym.town.markings``."""

from __future__ import annotations

import math

import numpy as np
from shapely.geometry.polygon import orient

from vtg_gym.render.mesh import Palette, TiledMeshBuilder
from vtg_gym.town import Prop, Town

TILE_M = 40.0


def build_town_meshes(town: Town, palette: Palette) -> TiledMeshBuilder:
    layout, spec, style = town.layout, town.spec, town.spec.style
    mb = TiledMeshBuilder(layout.bounds, TILE_M, palette)
    kerb = spec.kerb_height_m
    for ring in _rings(layout.road_area):
        mb.add_wall_along(ring, 0.0, kerb, style.kerb_color)  # kerb faces, facing the road
    for ring in _rings(layout.road_area.buffer(spec.sidewalk_width_m, quad_segs=4)):
        mb.add_wall_along(ring[::-1], 0.0, kerb, style.kerb_color)  # back edge of the sidewalk, facing the lots
    for prop in town.props:
        PROP_DRAWERS[prop.kind](mb, prop)
    return mb


def _rings(geom) -> list[np.ndarray]:
    """Boundary rings with the polygon's interior on their left."""
    polys = getattr(geom, "geoms", [geom])
    out = []
    for poly in polys:
        poly = orient(poly, 1.0)
        out.append(np.asarray(poly.exterior.coords))
        out.extend(np.asarray(r.coords) for r in poly.interiors)
    return out


def _draw_lamp(mb: TiledMeshBuilder, p: Prop) -> None:
    lx, ly, h = p.size
    mb.add_box(p.position, 0.0, (lx, ly, h), p.yaw, p.color)
    f = np.asarray(p.facing)
    arm_c = np.asarray(p.position) + f * 0.8
    mb.add_box(arm_c, h - 0.15, (0.12, 1.6, 0.12), math.atan2(f[1], f[0]) + math.pi / 2, p.color)
    mb.add_box(np.asarray(p.position) + f * 1.5, h - 0.3, (0.6, 0.35, 0.15), p.yaw, (0.95, 0.92, 0.75))


def _draw_tree(mb: TiledMeshBuilder, p: Prop) -> None:
    lx, ly, h = p.size
    trunk = h * 0.45
    mb.add_box(p.position, 0.0, (lx, ly, trunk), p.yaw, p.color)
    mb.add_box(p.position, trunk - 0.3, (2.6, 2.6, h - trunk + 0.3), p.yaw, p.accent)
    mb.add_box(p.position, trunk + 0.3, (2.0, 2.0, h - trunk - 0.3), p.yaw + math.pi / 4, p.accent)


def _draw_simple(mb: TiledMeshBuilder, p: Prop) -> None:
    mb.add_box(p.position, 0.0, p.size, p.yaw, p.color)


def _draw_building(mb: TiledMeshBuilder, p: Prop) -> None:
    """A box whose facade towards the road alternates wall and window strips, one pair per 3 m
    storey. Strips tile the facade instead of overlaying it: TinyRenderer pays for overdraw."""
    w, dpt, h = p.size
    c, s = math.cos(p.yaw), math.sin(p.yaw)
    ux, uy = np.array([c, s]) * w / 2, np.array([-s, c]) * dpt / 2
    centre = np.asarray(p.position)
    corners = [centre + sx * ux + sy * uy for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    f = np.asarray(p.facing)
    dark = tuple(0.35 * ch for ch in p.color)
    levels = [0.0]
    for z in np.arange(1.0, h - 1.5, 3.0):
        levels += [z, z + 1.3]
    levels.append(h)
    for k in range(4):
        a, b = corners[k], corners[(k + 1) % 4]
        edge = b - a
        outward = np.array([edge[1], -edge[0]])  # right of a counter-clockwise edge
        if np.dot(outward, f) > 0.5 * np.linalg.norm(edge):  # the facade facing the road
            for i, (z0, z1) in enumerate(zip(levels[:-1], levels[1:])):
                mb.add_quad([a[0], a[1], z0], [b[0], b[1], z0], [b[0], b[1], z1], [a[0], a[1], z1],
                            dark if i % 2 == 1 else p.color)
        else:
            mb.add_quad([a[0], a[1], 0.0], [b[0], b[1], 0.0], [b[0], b[1], h], [a[0], a[1], h], p.color)
    top = [np.array([q[0], q[1], h]) for q in corners]
    mb.add_quad(*top, p.accent)


PROP_DRAWERS = {"lamp": _draw_lamp, "tree": _draw_tree, "pole": _draw_simple, "fence": _draw_simple,
                "building": _draw_building}
