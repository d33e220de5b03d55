"""The road graph in flat numpy arrays, for moving many vehicles along lanes at once.

A position on the network is (lane id, s): the arc length along the lane's centre line from its start.
``pose`` turns arrays of such positions into world xy and heading in one vectorised lookup. Roads
are also addressed by (road index, t): t is the distance along the road's centre line from its
``start`` junction centre; each road carries one lane per direction.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vtg_gym.town import Town

NO_LIMIT_M_S = 100.0


@dataclass(frozen=True)
class RoadLanes:
    """The two lanes of road ``index``: ``forward`` runs from its start to its end junction."""

    index: int
    forward: int
    backward: int


class LaneNetwork:
    """Lanes of a town as flat arrays: points, arc lengths, headings, successors, speed limits."""

    def __init__(self, town: Town, turn_lateral_accel_m_s2: float):
        graph, layout = town.graph, town.layout
        self.town = town
        self.lanes = graph.lanes
        m = len(self.lanes)
        self.length = np.array([lane.length for lane in self.lanes])
        self.is_connector = np.array([lane.kind == "junction" for lane in self.lanes])
        self.npts = np.array([len(lane.points) for lane in self.lanes])
        self.offset = np.concatenate([[0], np.cumsum(self.npts)[:-1]]).astype(np.int64)
        self.spacing = self.length / np.maximum(self.npts - 1, 1)
        self.points = np.concatenate([lane.points for lane in self.lanes])
        seg = np.diff(self.points, axis=0, append=self.points[-1:])
        yaw = np.arctan2(seg[:, 1], seg[:, 0])
        last = self.offset + self.npts - 1  # the last point of a lane repeats its last segment's heading
        yaw[last] = yaw[last - 1]
        self.point_yaw = yaw
        self.successors = [np.array(graph.successors(i), dtype=np.int64) for i in range(m)]
        self.predecessors = [np.array(graph.predecessors(i), dtype=np.int64) for i in range(m)]
        self.node = [lane.where[0] if lane.kind == "junction" else lane.where[1] for lane in self.lanes]
        # Speed limit of a curved connector: v = sqrt(a_lat * R), with R its mean radius.
        turn = np.array([abs(lane.heading_change) for lane in self.lanes])
        radius = self.length / np.maximum(turn, 1e-6)
        self.speed_limit = np.where(self.is_connector & (turn > 0.2),
                                    np.sqrt(turn_lateral_accel_m_s2 * radius), NO_LIMIT_M_S)
        # Roads and their lanes.
        self.half_size = town.spec.junction_half_size_m
        self.roads = layout.roads
        by_ends = {lane.where: lane.id for lane in self.lanes if lane.kind == "road"}
        self.road_lanes = [RoadLanes(k, by_ends[(r.u, r.v)], by_ends[(r.v, r.u)]) for k, r in enumerate(self.roads)]
        self.lane_road = np.full(m, -1, dtype=np.int64)
        self.lane_forward = np.zeros(m, dtype=bool)
        for rl in self.road_lanes:
            self.lane_road[rl.forward], self.lane_forward[rl.forward] = rl.index, True
            self.lane_road[rl.backward] = rl.index
        self.road_lane_ids = np.flatnonzero(~self.is_connector)
        self._road_start = np.array([r.start for r in self.roads])
        self._road_dir = np.array([r.direction for r in self.roads])
        self._road_len = np.array([r.length for r in self.roads])
        self.lane_width = town.spec.lane_width_m

    # -- positions -----------------------------------------------------------------------------
    def pose(self, lane: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World xy (..., 2) and heading (...) of positions (lane, s); s is clipped to the lane."""
        lane = np.asarray(lane, dtype=np.int64)
        s = np.clip(s, 0.0, self.length[lane])
        f = s / self.spacing[lane]
        i0 = np.minimum(np.floor(f).astype(np.int64), self.npts[lane] - 2)
        frac = (f - i0)[..., None]
        idx = self.offset[lane] + i0
        xy = self.points[idx] * (1.0 - frac) + self.points[idx + 1] * frac
        return xy, self.point_yaw[idx]

    def road_t(self, lane: int, s: float) -> float:
        """Where lane position (lane, s) lies along its road, as t from the road's start [m]."""
        road = self.roads[self.lane_road[lane]]
        return s + self.half_size if self.lane_forward[lane] else road.length - self.half_size - s

    def lane_s(self, road: int, t: float) -> tuple[tuple[int, float], tuple[int, float]]:
        """The (lane, s) of the road's forward and backward lanes at road position t."""
        rl, length = self.road_lanes[road], self.roads[road].length
        return (rl.forward, t - self.half_size), (rl.backward, length - self.half_size - t)

    def locate(self, xy: np.ndarray, yaw: float, max_offset_m: float = 2.5,
               max_heading_error: float = 0.6) -> tuple[int, float] | None:
        """The road lane (not a connector) that a pose drives on, as (lane, s), or None."""
        rel = np.asarray(xy, dtype=float)[:2] - self._road_start
        t = (rel * self._road_dir).sum(1)
        lat = rel[:, 0] * self._road_dir[:, 1] - rel[:, 1] * self._road_dir[:, 0]  # right of the road's direction
        along = np.cos(yaw) * self._road_dir[:, 0] + np.sin(yaw) * self._road_dir[:, 1]
        forward = along > 0
        off = np.abs(np.where(forward, lat, -lat) - self.lane_width / 2)
        ok = (t >= self.half_size) & (t <= self._road_len - self.half_size) & (off <= max_offset_m)
        ok &= np.abs(along) >= np.cos(max_heading_error)
        if not ok.any():
            return None
        k = int(np.argmin(np.where(ok, off, np.inf)))
        rl = self.road_lanes[k]
        if forward[k]:
            return rl.forward, float(t[k] - self.half_size)
        return rl.backward, float(self._road_len[k] - self.half_size - t[k])

    def upstream(self, lane: int, s: float, reach_m: float) -> list[tuple[int, float]]:
        """Lanes from which a vehicle can reach position (lane, s) within ``reach_m``, each with the
        distance ``d`` such that a vehicle whose front is at s' on that lane is ``d - s'`` away."""
        out = [(lane, s)]
        frontier = [(lane, s)]
        while frontier:
            nxt = []
            for ln, d in frontier:
                for p in self.predecessors[ln]:
                    dp = d + self.length[p]
                    out.append((int(p), dp))
                    if dp < reach_m:  # its start is within reach: look further up
                        nxt.append((int(p), dp))
            frontier = nxt
        return out
