"""Buildings and roadside objects of a town, placed deterministically from the layout and a seed.

Props stand beside every road between its junctions: lamps near the kerb, trees in the middle of the
sidewalk, utility poles at its back edge; buildings and fences stand in the lots behind. Every prop
is solid: driving into one is a ``static`` collision.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from shapely.geometry import Polygon
from shapely.prepared import prep

from vtg_gym.geometry import right_of
from vtg_gym.town.layout import KERB_CORNER_RADIUS_M, TownLayout

RGB = tuple[float, float, float]

PROP_KINDS = ("lamp", "tree", "pole", "fence", "building")


@dataclass(frozen=True)
class Prop:
    """A static object: ``position`` is the centre of its footprint on the ground, ``size`` its
    footprint length (along ``yaw``), width and height in metres."""

    kind: str
    position: tuple[float, float]
    yaw: float
    size: tuple[float, float, float]
    color: RGB
    facing: tuple[float, float] = (0.0, 0.0)  # unit vector towards the road (buildings, lamps)
    accent: RGB = (0.0, 0.0, 0.0)  # second colour: roof, crown, window bands


def place_scenery(layout: TownLayout, seed: int) -> list[Prop]:
    rng = np.random.default_rng(seed)
    spec, style = layout.spec, layout.spec.style
    half_road = spec.road_width_m / 2
    sw = spec.sidewalk_width_m
    clear = spec.junction_half_size_m + KERB_CORNER_RADIUS_M + 2.0  # keep junction corners free
    lots = prep(layout.lot_area)
    props: list[Prop] = []
    footprints: list[Polygon] = []
    for road in layout.roads:
        d = road.direction
        yaw = float(np.arctan2(d[1], d[0]))
        usable = road.length - 2 * clear
        if usable <= 4.0:
            continue
        for side in (1.0, -1.0):  # right side, then left side of the road direction
            n = right_of(d) * side  # unit normal from the centre line to this side
            base = road.start + d * clear

            def at(s: float, offset: float) -> tuple[float, float]:
                q = base + d * s + n * offset
                return float(q[0]), float(q[1])

            lamp_s = _stations(rng, usable, style.lamp_spacing_m, phase=0.5 if side > 0 else 0.0)
            for s in lamp_s:
                props.append(Prop("lamp", at(s, half_road + 0.6), yaw, (0.25, 0.25, 6.5), style.lamp_color,
                                  facing=(float(-n[0]), float(-n[1]))))
            for s in _stations(rng, usable, style.tree_spacing_m, phase=0.25):
                if min((abs(s - t) for t in lamp_s), default=99.0) < 3.0:
                    continue
                crown = style.tree_crown_colors[int(rng.integers(len(style.tree_crown_colors)))]
                height = float(rng.uniform(4.5, 7.0))
                props.append(Prop("tree", at(s, half_road + sw * 0.5), float(rng.uniform(0, np.pi)),
                                  (0.35, 0.35, height), style.tree_trunk_color, accent=crown))
            for s in _stations(rng, usable, style.pole_spacing_m, phase=0.75):
                props.append(Prop("pole", at(s, half_road + sw - 0.35), yaw, (0.28, 0.28, 8.0), style.pole_color))
            _place_buildings(rng, layout, road, side, n, yaw, base, usable, lots, footprints, props)
    return props


def _stations(rng: np.random.Generator, length: float, spacing: float, phase: float) -> list[float]:
    """Positions along [0, length] every ``spacing`` metres (starting at ``phase * spacing``), jittered."""
    if spacing <= 0:
        return []
    s = np.arange(phase * spacing, length, spacing)
    s = s + rng.uniform(-0.15, 0.15, len(s)) * spacing
    return [float(x) for x in s if 0.5 <= x <= length - 0.5]


def _place_buildings(rng, layout, road, side, n, yaw, base, usable, lots, footprints, props) -> None:
    style, spec = layout.spec.style, layout.spec
    front = spec.road_width_m / 2 + spec.sidewalk_width_m + style.building_setback_m
    s = float(rng.uniform(0.0, 4.0))
    d = road.direction
    while s < usable:
        width = float(rng.uniform(*style.building_width_m))
        depth = float(rng.uniform(8.0, 16.0))
        gap = float(rng.uniform(1.0, 5.0))
        if s + width > usable:
            break
        centre = base + d * (s + width / 2) + n * (front + depth / 2)
        poly = _rect(centre, d, width, depth)
        fenced_yard = rng.random() < style.fence_probability
        if not fenced_yard and lots.contains(poly) and not any(poly.intersects(f) for f in footprints):
            footprints.append(poly)
            color = style.building_colors[int(rng.integers(len(style.building_colors)))]
            height = float(rng.uniform(*style.building_height_m))
            props.append(Prop("building", (float(centre[0]), float(centre[1])), yaw, (width, depth, height), color,
                              facing=(float(-n[0]), float(-n[1])), accent=style.roof_color))
        elif fenced_yard:
            fc = base + d * (s + width / 2) + n * (front - style.building_setback_m + 0.3)
            fpoly = _rect(fc, d, width, 0.1)
            if lots.contains(fpoly):
                props.append(Prop("fence", (float(fc[0]), float(fc[1])), yaw, (width, 0.1, 1.3), style.fence_color))
        s += width + gap


def _rect(centre: np.ndarray, d: np.ndarray, length: float, width: float) -> Polygon:
    u, v = d * length / 2, right_of(d) * width / 2
    return Polygon([centre - u - v, centre + u - v, centre + u + v, centre - u + v])
