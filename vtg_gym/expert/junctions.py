"""Junction gating: wait at the stop line while another vehicle is inside the junction ahead.

Traffic vehicles never drive into anything in their path, the ego included (``vtg_gym.traffic``). An
ego that stops *inside* a junction, in the swept path of a vehicle turning across it, is waited for by
that vehicle while it waits for the vehicle: both stand still until the time limit. So before entering
a junction the expert looks at the junction's area (the circle through its connectors' ends): while a
vehicle that is not simply driving ahead of us on our own route is inside it (and, when its way
ahead is known, whose way meets ours in the junction), the expert stops ``stop_line_m`` before the
route's connector and lets it clear the junction first.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from vtg_gym.routing.route import Route
from vtg_gym.traffic.base import Obstacle
from vtg_gym.collision import CollisionClass


@dataclass(frozen=True)
class JunctionSpan:
    """One junction on the route: where the route's connector starts and ends, and the junction's area."""

    s_start: float
    s_end: float
    centre: np.ndarray
    radius: float


def route_junctions(route: Route, graph) -> list[JunctionSpan]:
    """The junctions the route crosses, from the road graph's connector lanes."""
    kinds = np.array([graph.lanes[int(i)].kind == "junction" for i in route.lane_id])
    spans = []
    edges = np.diff(np.concatenate([[0], kinds.astype(np.int8), [0]]))
    for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)):
        node = graph.lanes[int(route.lane_id[a])].where[0]
        ends = np.array([p for lane in graph.lanes if lane.kind == "junction" and lane.where[0] == node
                         for p in (lane.points[0], lane.points[-1])])
        centre = ends.mean(axis=0)
        radius = float(np.linalg.norm(ends - centre, axis=1).max())
        spans.append(JunctionSpan(float(route.s[a]), float(route.s[b - 1]), centre, radius))
    return spans


def junction_gate(route: Route, spans: list[JunctionSpan], s_front: float, obstacles: list[Obstacle],
                  ego_width: float, preview_m: float, inner_margin_m: float = 0.5,
                  crosses: Callable[[Obstacle, JunctionSpan], bool] | None = None) -> float:
    """Distance [m] from the front bumper to where the ego must wait, or inf if the way is clear.
    ``crosses(vehicle, span)``, if given, says whether a vehicle whose way ahead is known
    (``Obstacle.path``) comes into the ego's way through that junction: only those are waited for."""
    for span in spans:
        if span.s_end < s_front:
            continue  # behind us
        if span.s_start < s_front or span.s_start - s_front > preview_m:
            return np.inf  # already inside (committed) or too far to matter
        for ob in obstacles:
            if ob.kind != CollisionClass.VEHICLE:
                continue
            pos = np.asarray(ob.position, float)
            if np.linalg.norm(pos - span.centre) > span.radius - inner_margin_m:
                continue
            if crosses is not None and len(ob.path) >= 2 and not crosses(ob, span):
                continue  # its way through the junction stays clear of ours
            # a vehicle ahead on our own route, going our way, is followed, not waited for
            lo = int(np.searchsorted(route.s, s_front))
            hi = int(np.searchsorted(route.s, span.s_end + 15.0))
            pts = route.xy[lo:hi]
            if len(pts):
                k = int(np.argmin(np.linalg.norm(pts - pos, axis=1)))
                on_route = np.linalg.norm(pts[k] - pos) < ego_width / 2 + 1.0
                aligned = np.cos(ob.yaw - route.yaw[lo + k]) > 0.9
                if on_route and aligned:
                    continue
            return span.s_start - s_front
        return np.inf
    return np.inf
