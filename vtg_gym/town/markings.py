"""Where the road markings are: a dashed centre line, solid edge lines, a zebra crossing on every
junction arm ``CROSSWALK_DISTANCE_M`` from the junction centre (where pedestrians cross: the traffic's
``PedestrianBehaviour`` default) and stop lines at junctions with a choice. One design for the
ground raster that draws them (``vtg_gym.render.ground``) and the traffic that walks them."""

from __future__ import annotations

import numpy as np
from shapely.geometry import Polygon

from vtg_gym.geometry import right_of
from vtg_gym.town import Town

CROSSWALK_DISTANCE_M = 16.0  #: a junction arm's zebra crossing, from the junction centre [m]
CROSSING_LENGTH_M = 3.0  #: the zebra's length along the road [m]
DASH_M, DASH_PERIOD_M, LINE_W_M = 3.0, 7.5, 0.15  #: centre-line dash, its period, line width [m]


def _strip(a: np.ndarray, b: np.ndarray, width: float) -> Polygon:
    d = (b - a) / np.linalg.norm(b - a)
    n = right_of(d) * width / 2
    return Polygon([a - n, b - n, b + n, a + n])


def marking_polygons(town: Town) -> list[tuple[Polygon, tuple[float, float, float]]]:
    """Road markings: a dashed centre line, solid edge lines, a zebra crossing on every junction arm
    (where pedestrians cross, see ``vtg_gym.traffic``) and stop lines at junctions with a choice."""
    spec, style, layout = town.spec, town.spec.style, town.layout
    half = spec.road_width_m / 2
    crossing = CROSSWALK_DISTANCE_M
    out = []
    for road in layout.roads:
        d, n = road.direction, right_of(road.direction)
        clear = crossing + CROSSING_LENGTH_M / 2 + 1.4  # lines start past the crossing and stop line
        length = road.length - 2 * clear
        if length <= 0:
            continue
        a = road.start + d * clear
        for s in np.arange(DASH_PERIOD_M / 2, length - DASH_M, DASH_PERIOD_M):
            out.append((_strip(a + d * s, a + d * (s + DASH_M), LINE_W_M), style.marking_color))
        for side in (1, -1):
            off = n * side * (half - 0.35)
            out.append((_strip(a + off, a + d * length + off, LINE_W_M * 0.8), style.edge_line_color))
        for node, centre, out_dir in ((road.v, road.end, -d), (road.u, road.start, d)):
            # A zebra crossing across the arm where pedestrians cross, and (at junctions with a
            # choice) a stop line on the incoming lane just before it.
            mid = centre + out_dir * crossing
            across = right_of(out_dir)
            for k in np.arange(-half + 0.45, half - 0.3, 1.0):
                c = mid + across * (k + 0.25)
                out.append((_strip(c - out_dir * CROSSING_LENGTH_M / 2, c + out_dir * CROSSING_LENGTH_M / 2, 0.5),
                            style.marking_color))
            if layout.junction_degree[node] >= 3:
                stop = centre + out_dir * (crossing + CROSSING_LENGTH_M / 2 + 1.0)
                incoming = -right_of(out_dir)  # the lane arriving at `node` lies left of the outgoing direction
                out.append((_strip(stop + incoming * 0.15, stop + incoming * (half - 0.35), 0.4), style.marking_color))
    return out
