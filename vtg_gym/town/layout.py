"""From a ``TownSpec`` to the town's ground geometry and its road graph.

Everything here is 2D (x east, y north, metres) and deterministic: the road surface is the union of
the road rectangles, with kerb corners rounded by a morphological closing of radius
``KERB_CORNER_RADIUS_M``; sidewalks are a band of ``sidewalk_width_m`` around it; lots are the rest.
Lanes are offset half a lane width to the right of each road's centre line (right-hand traffic) and
stop ``junction_half_size_m`` short of each junction centre, where connectors (Bezier curves tangent to
both lanes) take over.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from shapely import box as shapely_box
from shapely.geometry import LineString
from shapely.geometry.base import BaseGeometry
from shapely.ops import unary_union

from vtg_gym.geometry import cubic_bezier, resample_polyline, right_of
from vtg_gym.town.road_graph import LANE_SPACING_M, Lane, RoadGraph, Turn
from vtg_gym.town.spec import TownSpec

KERB_CORNER_RADIUS_M = 8.0
TOWN_MARGIN_M = 45.0


@dataclass(frozen=True)
class Road:
    """A straight two-way road between junction nodes ``u`` and ``v``."""

    u: str
    v: str
    start: np.ndarray  # centre of junction u
    end: np.ndarray  # centre of junction v

    @property
    def direction(self) -> np.ndarray:
        d = self.end - self.start
        return d / np.linalg.norm(d)

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.end - self.start))


@dataclass
class TownLayout:
    """Ground geometry (shapely) and the road graph of a town."""

    spec: TownSpec
    roads: list[Road]
    road_area: BaseGeometry
    sidewalk_area: BaseGeometry
    lot_area: BaseGeometry
    bounds: tuple[float, float, float, float]
    graph: RoadGraph
    junction_degree: dict[str, int]

    @property
    def name(self) -> str:
        return self.spec.name


def build_layout(spec: TownSpec) -> TownLayout:
    nodes = {k: np.asarray(v, dtype=float) for k, v in spec.nodes.items()}
    roads = [Road(u, v, nodes[u], nodes[v]) for u, v in spec.roads]
    w = spec.road_width_m
    road_polys = [LineString([r.start, r.end]).buffer(w / 2, cap_style="flat") for r in roads]
    road_polys += [shapely_box(p[0] - w / 2, p[1] - w / 2, p[0] + w / 2, p[1] + w / 2) for p in nodes.values()]
    rc = KERB_CORNER_RADIUS_M
    road_area = unary_union(road_polys).buffer(rc, quad_segs=4).buffer(-rc, quad_segs=4)
    xy = np.array(list(nodes.values()))
    lo, hi = xy.min(axis=0) - TOWN_MARGIN_M, xy.max(axis=0) + TOWN_MARGIN_M
    bounds = (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
    town_box = shapely_box(*bounds)
    walk_outer = road_area.buffer(spec.sidewalk_width_m, quad_segs=4)
    sidewalk_area = walk_outer.difference(road_area).intersection(town_box)
    lot_area = town_box.difference(walk_outer)
    degree = {n: 0 for n in nodes}
    for r in roads:
        degree[r.u] += 1
        degree[r.v] += 1
    graph = _build_graph(spec, nodes, roads)
    return TownLayout(spec, roads, road_area, sidewalk_area, lot_area, bounds, graph, degree)


def _build_graph(spec: TownSpec, nodes: dict[str, np.ndarray], roads: list[Road]) -> RoadGraph:
    h = spec.junction_half_size_m
    half_lane = spec.lane_width_m / 2
    lanes: list[Lane] = []
    incoming: dict[str, list[tuple[np.ndarray, int]]] = {n: [] for n in nodes}  # node -> (arm dir, lane id)
    outgoing: dict[str, list[tuple[np.ndarray, int]]] = {n: [] for n in nodes}
    for r in roads:
        for a, b in ((r.u, r.v), (r.v, r.u)):
            pa, pb = nodes[a], nodes[b]
            d = (pb - pa) / np.linalg.norm(pb - pa)
            off = right_of(d) * half_lane
            pts = resample_polyline(np.stack([pa + d * h + off, pb - d * h + off]), LANE_SPACING_M)
            lane = Lane(len(lanes), "road", Turn.STRAIGHT, pts, (a, b))
            lanes.append(lane)
            outgoing[a].append((d, lane.id))
            incoming[b].append((-d, lane.id))
    successors: dict[int, list[int]] = {lane.id: [] for lane in lanes}
    for n in nodes:
        for arm_in, lane_in in incoming[n]:
            for arm_out, lane_out in outgoing[n]:
                if np.dot(arm_in, arm_out) > 0.99:  # no U-turns
                    continue
                p0, p3 = lanes[lane_in].points[-1], lanes[lane_out].points[0]
                pts = _connector(p0, -arm_in, p3, arm_out)
                t_in = -arm_in
                delta = float(np.arctan2(t_in[0] * arm_out[1] - t_in[1] * arm_out[0], np.dot(t_in, arm_out)))
                conn = Lane(len(lanes), "junction", Turn.from_heading_change(delta), pts, (n,))
                lanes.append(conn)
                successors[lane_in].append(conn.id)
                successors[conn.id] = [lane_out]
    return RoadGraph(lanes, successors)


def _connector(p0: np.ndarray, t0: np.ndarray, p3: np.ndarray, t1: np.ndarray) -> np.ndarray:
    """A curve from p0 (heading t0) to p3 (heading t1): a line if they align, else a cubic Bezier
    whose handles approximate the circular arc tangent to both headings."""
    cross = float(t0[0] * t1[1] - t0[1] * t1[0])
    if abs(cross) < 1e-6:
        return resample_polyline(np.stack([p0, p3]), LANE_SPACING_M)
    # Intersection of the two tangent lines: p0 + a t0 = p3 - b t1.
    a, b = np.linalg.solve(np.stack([t0, t1], axis=1), p3 - p0)
    theta = abs(float(np.arctan2(cross, np.dot(t0, t1))))
    radius = min(a, b) / np.tan(theta / 2)
    k = 4.0 / 3.0 * np.tan(theta / 4) * radius
    dense = cubic_bezier(p0, p0 + t0 * k, p3 - t1 * k, p3, 200)
    return resample_polyline(dense, LANE_SPACING_M)
