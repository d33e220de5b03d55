"""Junction negotiation: conflicts between connectors, precomputed from their geometry, and a
first-come-first-served reservation of connectors.

Two connectors of a junction conflict when the areas swept by a vehicle footprint (the largest
traffic vehicle plus a margin) along them intersect; each path is extended by the tail of the
lane before it and the head of the lane after it, so merges onto one exit lane and diverges
from one entry lane conflict too. For each conflicting pair (A, B), ``zone_end[A, B]`` is the
furthest progress along A (of a vehicle's centre, metres from A's start; negative on the lane
before A) at which the footprint still touches B's swept area: a vehicle on A blocks B until it is
past that point.

A vehicle first in line on its lane asks for its next connector when it comes near the stop line.
Requests are served in the order they were made (ties by vehicle index): a request is granted when
no vehicle holding a conflicting connector is still in the conflict zone, no earlier waiting
request conflicts with it, its exit lane has room for the vehicle (no blocking of the junction)
and the ego vehicle is not in its way. The ego takes no part in the reservations, but it counts as
holding every connector it is on (while it is in a conflict zone of it) or will enter within a few
seconds (``vehicles.EGO_LOOKAHEAD_STEPS_S``): a vehicle that entered a junction across an ego's way
would have to stop in it for the ego, and the ego perhaps for it. Without a grant, a vehicle stops
at the stop line.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import shapely
from shapely.geometry import Polygon

from vtg_gym.town import Town
from vtg_gym.traffic import obb

#: The footprint swept along a connector: half length and half width of the largest traffic vehicle
#: (4.9 x 2.0 m) plus a margin [m].
SWEPT_HALF_LENGTH_M = 2.45 + 0.35
SWEPT_HALF_WIDTH_M = 1.0 + 0.3
TAIL_M = 3.0  # of the lane before a connector
HEAD_M = 6.0  # of the lane after it
STEP_M = 0.5


@dataclass(frozen=True)
class ConnectorGeometry:
    """Conflicts of all connectors of a town (indexed by lane id; road lanes have none).

    zone_end: (n_lanes, n_lanes) progress bound described in the module docstring, -inf where the
        pair does not conflict (or is not a pair of connectors of one junction).
    release: progress along a connector after which its vehicle conflicts with nothing [m].
    path: per connector, its extended centre line sampled every ``STEP_M`` (for the ego test);
        path_s and path_yaw: the progress (as in ``zone_end``) and heading of each of its points.
    """

    zone_end: np.ndarray
    release: np.ndarray
    path: dict[int, np.ndarray]
    path_s: dict[int, np.ndarray] = field(default_factory=dict)  # progress of each path point [m]
    path_yaw: dict[int, np.ndarray] = field(default_factory=dict)  # heading at each path point [rad]

    def conflicts(self, a: int, b: int) -> bool:
        return bool(np.isfinite(self.zone_end[a, b]))


def _extended_path(town: Town, lane_id: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points, headings and progress of a connector's path with its entry tail and exit head."""
    g = town.graph
    lane = g.lanes[lane_id]
    before = g.lanes[g.predecessors(lane_id)[0]]
    after = g.lanes[g.successors(lane_id)[0]]
    pieces, prog = [], []
    tail = before.s[-1] - before.s
    k = tail <= TAIL_M + 1e-9
    pieces.append(before.points[k][:-1])
    prog.append(-tail[k][:-1])
    pieces.append(lane.points)
    prog.append(lane.s)
    k = after.s <= HEAD_M + 1e-9
    pieces.append(after.points[k][1:])
    prog.append(lane.length + after.s[k][1:])
    pts, progress = np.concatenate(pieces), np.concatenate(prog)
    # Resample uniformly in progress.
    grid = np.arange(progress[0], progress[-1] + 1e-9, STEP_M)
    xy = np.stack([np.interp(grid, progress, pts[:, 0]), np.interp(grid, progress, pts[:, 1])], axis=1)
    d = np.diff(xy, axis=0, append=xy[-1:] + (xy[-1:] - xy[-2:-1]))
    return xy, np.arctan2(d[:, 1], d[:, 0]), grid


@lru_cache(maxsize=8)
def connector_geometry(town: Town) -> ConnectorGeometry:
    """Precompute the conflicts of a town's connectors (cached per town)."""
    g = town.graph
    m = len(g.lanes)
    conns = [lane.id for lane in g.lanes if lane.kind == "junction"]
    feet, swept, paths, progs, yaws = {}, {}, {}, {}, {}
    for c in conns:
        xy, yaw, prog = _extended_path(town, c)
        corners = obb.corners(xy, yaw, np.full(len(xy), SWEPT_HALF_LENGTH_M), np.full(len(xy), SWEPT_HALF_WIDTH_M))
        polys = shapely.polygons(corners)
        feet[c], swept[c], paths[c], progs[c], yaws[c] = polys, shapely.union_all(polys), xy, prog, yaw
    zone_end = np.full((m, m), -np.inf)
    by_node: dict[str, list[int]] = {}
    for c in conns:
        by_node.setdefault(g.lanes[c].where[0], []).append(c)
    for group in by_node.values():
        for a in group:
            for b in group:
                if a == b:
                    continue
                hit = shapely.intersects(feet[a], swept[b])
                if hit.any():
                    zone_end[a, b] = float(progs[a][np.flatnonzero(hit).max()])
    release = np.full(m, -np.inf)
    for c in conns:
        row = zone_end[c]
        release[c] = max(float(row[np.isfinite(row)].max()) if np.isfinite(row).any() else 0.0, g.lanes[c].length)
    return ConnectorGeometry(zone_end, release, paths, progs, yaws)


def waiting_overlaps(town: Town, stop_margin_m: float = 0.5) -> list[tuple[int, int]]:
    """(road lane, connector) pairs where a vehicle waiting at the lane's stop line would touch a
    connector's swept area (a geometry check: it should be empty for the shipped towns)."""
    geo = connector_geometry(town)
    g = town.graph
    out = []
    for lane in g.lanes:
        if lane.kind != "road":
            continue
        s = lane.length - stop_margin_m - SWEPT_HALF_LENGTH_M
        i = int(np.searchsorted(lane.s, s))
        d = lane.points[min(i + 1, len(lane.points) - 1)] - lane.points[i]
        yaw = np.arctan2(d[1], d[0])
        foot = Polygon(obb.corners(lane.points[i], np.array(yaw), np.array(2.45), np.array(1.0)))
        node = lane.where[1]
        for c, xy in geo.path.items():
            if g.lanes[c].where[0] != node or c in g.successors(lane.id):
                continue
            if shapely.LineString(xy).buffer(SWEPT_HALF_WIDTH_M).intersects(foot):
                out.append((lane.id, c))
    return out


class JunctionManager:
    """First-come-first-served reservations of connectors, for vehicles indexed 0..n-1."""

    def __init__(self, geometry: ConnectorGeometry, lane_length: np.ndarray, lane_node: list[str], n: int):
        self.geo = geometry
        self.lane_length = lane_length
        self.lane_node = lane_node
        self.held = np.full(n, -1, dtype=np.int64)  # connector reserved by each vehicle
        self.offset = np.zeros(n)  # progress along the held connector = s + offset
        self.request = np.full(n, -1, dtype=np.int64)
        self.request_tick = np.zeros(n, dtype=np.int64)
        self.tick_count = 0
        self.granted_total = 0

    def reset(self) -> None:
        self.held[:] = -1
        self.request[:] = -1
        self.offset[:] = 0.0
        self.tick_count = 0
        self.granted_total = 0

    def on_lane_change(self, i: int, old_lane_length: float) -> None:
        """Vehicle i moved onto its next lane (its s dropped by the old lane's length)."""
        if self.held[i] >= 0:
            self.offset[i] += old_lane_length

    def progress(self, s: np.ndarray) -> np.ndarray:
        return s + self.offset

    def update(self, s: np.ndarray, requests: dict[int, int], current_lane: np.ndarray,
               blocked: np.ndarray) -> None:
        """One tick: release finished reservations, queue new requests, grant what can be granted.

        s: each vehicle's arc length on its current lane; requests: vehicle -> connector it asks for
        now (vehicles first in line near a stop line); blocked: per lane id, connectors that may not
        be granted this tick (ego in the way, exit lane full or crossed by a pedestrian).
        """
        self.tick_count += 1
        prog = s + self.offset
        held = self.held >= 0
        done = held & (prog > self.geo.release[np.maximum(self.held, 0)])
        self.held[done] = -1
        for i, conn in requests.items():
            if self.held[i] >= 0:  # still clearing its last junction: ask once that is done
                continue
            if self.request[i] != conn:
                self.request[i] = conn
                self.request_tick[i] = self.tick_count
        pending = np.flatnonzero(self.request >= 0)
        if len(pending) == 0:
            return
        order = pending[np.lexsort((pending, self.request_tick[pending]))]
        holders = np.flatnonzero(self.held >= 0)
        waiting: list[int] = []
        for i in order:
            a = int(self.request[i])
            ok = not blocked[a]
            if ok and len(holders):
                ze = self.geo.zone_end[self.held[holders], a]
                ok = not np.any(prog[holders] <= ze)
            if ok:
                ok = not any(np.isfinite(self.geo.zone_end[w, a]) for w in waiting)
            if ok:
                self.held[i] = a
                self.offset[i] = -self.lane_length[current_lane[i]]
                self.request[i] = -1
                holders = np.append(holders, i)
                prog[i] = s[i] + self.offset[i]
                self.granted_total += 1
            else:
                waiting.append(a)
