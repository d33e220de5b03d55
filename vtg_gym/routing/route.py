"""A planned route: a dense centre-line polyline from start to goal, with the command at every point.

The command is ``LEFT``/``RIGHT`` from ``command_distance_m`` before the junction where the route
turns until the junction lane (connector) is driven through, and ``STRAIGHT`` everywhere else.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vtg_gym.geometry import arc_lengths, headings, wrap_angle
from vtg_gym.routing.command import Command
from vtg_gym.town.road_graph import RoadGraph, Turn

_TURN_COMMAND = {Turn.LEFT: Command.LEFT, Turn.RIGHT: Command.RIGHT, Turn.STRAIGHT: Command.STRAIGHT}


@dataclass(frozen=True)
class RouteProjection:
    """Where a pose lies relative to the route."""

    s: float  # arc length of the nearest route point [m]
    index: int  # index of that point
    lateral: float  # signed offset from the centre line, left positive [m]
    heading_error: float  # pose yaw minus route yaw, wrapped [rad]


class Route:
    """Route points ``xy`` (N x 2), arc length ``s``, heading ``yaw``, lane id and command per point."""

    def __init__(self, graph: RoadGraph, lane_path: list[int], start_index: int, goal_index: int,
                 command_distance_m: float = 20.0):
        pieces, lane_ids = [], []
        for k, lane_id in enumerate(lane_path):
            lane = graph.lanes[lane_id]
            lo = start_index if k == 0 else 1  # lanes share their end points: drop the duplicate
            hi = goal_index + 1 if k == len(lane_path) - 1 else len(lane.points)
            if k == 0 and len(lane_path) == 1:
                lo = start_index
            pieces.append(lane.points[lo:hi])
            lane_ids.append(np.full(max(hi - lo, 0), lane_id))
        self.lane_path = list(lane_path)
        self.start_index, self.goal_index = start_index, goal_index
        self.xy = np.concatenate(pieces)
        self.lane_id = np.concatenate(lane_ids)
        if len(self.xy) < 2:
            raise ValueError("a route needs at least two points")
        self.s = arc_lengths(self.xy)
        self.yaw = headings(self.xy)
        turns = np.array([graph.lanes[i].turn != Turn.STRAIGHT for i in self.lane_id])
        turn_cmd = np.array([_TURN_COMMAND[graph.lanes[i].turn] for i in self.lane_id], dtype=np.int8)
        self.command = np.full(len(self.xy), int(Command.STRAIGHT), dtype=np.int8)
        self.command[turns] = turn_cmd[turns]
        # Announce each turn command_distance_m before its connector starts.
        starts = np.flatnonzero(turns & ~np.concatenate([[False], turns[:-1]]))
        for i in starts:
            before = (self.s >= self.s[i] - command_distance_m) & (np.arange(len(self.s)) < i)
            self.command[before] = turn_cmd[i]
        self.command_distance_m = command_distance_m

    @property
    def length(self) -> float:
        return float(self.s[-1])

    @property
    def goal(self) -> np.ndarray:
        return self.xy[-1]

    def project(self, xy: np.ndarray, yaw: float, s_hint: float | None = None,
                back_m: float = 10.0, ahead_m: float = 40.0) -> RouteProjection:
        """Project a pose onto the route, searching ``[s_hint - back_m, s_hint + ahead_m]`` when a
        hint (the previous projection) is given, so that a route crossing itself is not confused."""
        if s_hint is None:
            lo, hi = 0, len(self.s)
        else:
            lo = int(np.searchsorted(self.s, s_hint - back_m))
            hi = max(int(np.searchsorted(self.s, s_hint + ahead_m)), lo + 1)
        d = np.linalg.norm(self.xy[lo:hi] - np.asarray(xy)[None, :2], axis=1)
        i = lo + int(np.argmin(d))
        t = np.array([np.cos(self.yaw[i]), np.sin(self.yaw[i])])
        rel = np.asarray(xy)[:2] - self.xy[i]
        lateral = float(t[0] * rel[1] - t[1] * rel[0])
        # Refine s along the tangent (points are 0.5 m apart).
        s = float(np.clip(self.s[i] + float(t @ rel), 0.0, self.length))
        return RouteProjection(s, i, lateral, float(wrap_angle(yaw - self.yaw[i])))

    def index_at(self, s: float) -> int:
        return int(min(np.searchsorted(self.s, s), len(self.s) - 1))
