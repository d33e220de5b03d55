"""Where pedestrians walk and cross: walking loops on the sidewalks and crossings of the roads.

Every sidewalk carries two walking lines at ``walk_offsets_m`` from the kerb: the rings of the road
area grown by those distances (one ring around each block and one around the whole town). Each
ring is a closed loop, oriented with the road on its left; people on line 0 walk against that
orientation (road on their right), on line 1 along it, so everyone keeps to the right.

A crossing goes straight across a road at road position t: from a walking-line point to the kerb
(where the pedestrian waits), across the carriageway to the far kerb, and on to a walking line
there. Crosswalks lie ``crosswalk_distance_m`` from each junction centre on every arm; mid-block
crossings anywhere at least ``midblock_end_clearance_m`` further from the junctions, away from lamps,
trees and poles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from shapely.geometry.polygon import orient

from vtg_gym.geometry import resample_polyline, right_of
from vtg_gym.town import Town
from vtg_gym.traffic.config import PedestrianBehaviour

RING_SPACING_M = 0.5
PROP_CLEARANCE_M = 1.0  # a mid-block crossing keeps this far (along the road) from a lamp, tree or pole
CROSSWALK_SPLIT_M = 0.35  # people crossing from either side walk this far beside the crossing line


@dataclass(frozen=True)
class Crossing:
    """One crossing of a road: ``points`` line point -> kerb -> far kerb -> far line point (4, 2);
    the far walking position (``to_loop``, ``to_s``); the lanes it crosses as (lane id, s)."""

    road: int
    t: float
    side: int  # +1: starts right of the road's direction, -1: left
    points: np.ndarray
    to_loop: int
    to_s: float
    lanes: tuple[tuple[int, float], ...]


class SidewalkNetwork:
    """Walking loops as flat arrays, their relation to the roads, and crossing geometry."""

    def __init__(self, town: Town, behaviour: PedestrianBehaviour, lane_s):
        layout, spec = town.layout, town.spec
        self.cfg = behaviour
        self.roads = layout.roads
        self.half_road = spec.road_width_m / 2
        self._lane_s = lane_s  # (road, t) -> ((forward lane, s), (backward lane, s))
        pts, lines, offs, counts, lengths, dirs = [], [], [], [], [], []
        n = 0
        for line, d in enumerate(behaviour.walk_offsets_m):
            grown = orient(layout.road_area.buffer(d, quad_segs=8), 1.0)
            for ring in [grown.exterior, *grown.interiors]:
                xy = resample_polyline(np.asarray(ring.coords), RING_SPACING_M)[:-1]  # closed: drop the repeat
                seg = np.linalg.norm(np.diff(np.vstack([xy, xy[:1]]), axis=0), axis=1)
                pts.append(xy)
                offs.append(n)
                counts.append(len(xy))
                lengths.append(float(seg.sum()))
                lines.append(line)
                dirs.append(-1.0 if line == 0 else 1.0)
                n += len(xy)
        self.points = np.concatenate(pts)
        self.loop_offset = np.array(offs, dtype=np.int64)
        self.loop_count = np.array(counts, dtype=np.int64)
        self.loop_length = np.array(lengths)
        self.loop_line = np.array(lines, dtype=np.int64)
        self.loop_dir = np.array(dirs)
        self.spacing = self.loop_length / self.loop_count
        self.point_loop = np.concatenate([np.full(c, k) for k, c in enumerate(counts)])
        self._map_points_to_roads(behaviour)
        self._props = self._prop_stations(town)
        self.crosswalks = self._crosswalk_triggers(behaviour)
        #: per ring point, the index of the crosswalk trigger there (-1: none)
        self.point_trigger = np.full(len(self.points), -1, dtype=np.int64)
        for k, (loop, s, *_rest) in enumerate(self.crosswalks):
            self.point_trigger[self.point_index(np.array(loop), np.array(s))] = k

    # -- positions ---------------------------------------------------------------------------------
    def pose(self, loop: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """xy (n, 2) and the heading of the loop's orientation at (loop, s) (s wraps around)."""
        loop = np.asarray(loop, dtype=np.int64)
        n = self.loop_count[loop]
        f = np.mod(s, self.loop_length[loop]) / self.spacing[loop]
        i0 = np.floor(f).astype(np.int64) % n
        i1 = (i0 + 1) % n
        frac = (f - np.floor(f))[..., None]
        a, b = self.points[self.loop_offset[loop] + i0], self.points[self.loop_offset[loop] + i1]
        d = b - a
        return a * (1 - frac) + b * frac, np.arctan2(d[..., 1], d[..., 0])

    def point_index(self, loop: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Index into ``points`` of the ring point nearest to (loop, s)."""
        loop = np.asarray(loop, dtype=np.int64)
        i = np.rint(np.mod(s, self.loop_length[loop]) / self.spacing[loop]).astype(np.int64) % self.loop_count[loop]
        return self.loop_offset[loop] + i

    def nearest(self, xy: np.ndarray, line: int) -> tuple[int, float]:
        """(loop, s) of the point of walking line ``line`` nearest to xy."""
        cand = np.flatnonzero(self.loop_line[self.point_loop] == line)
        k = cand[np.argmin(np.linalg.norm(self.points[cand] - xy, axis=1))]
        loop = int(self.point_loop[k])
        return loop, float((k - self.loop_offset[loop]) * self.spacing[loop])

    # -- roads ---------------------------------------------------------------------------------------
    def _map_points_to_roads(self, cfg: PedestrianBehaviour) -> None:
        """For each ring point beside a straight stretch of road: the road, t and side; else road -1."""
        starts = np.array([r.start for r in self.roads])
        dirs = np.array([r.direction for r in self.roads])
        lens = np.array([r.length for r in self.roads])
        rel = self.points[:, None, :] - starts[None, :, :]
        t = (rel * dirs[None]).sum(-1)
        normal = np.stack([dirs[:, 1], -dirs[:, 0]], axis=1)  # right of each road's direction
        lat = (rel * normal[None]).sum(-1)
        want = self.half_road + np.asarray(cfg.walk_offsets_m)[self.loop_line[self.point_loop]]
        err = np.abs(np.abs(lat) - want[:, None])
        ok = (t >= 0) & (t <= lens[None]) & (err < 0.3)
        err = np.where(ok, err, np.inf)
        road = np.argmin(err, axis=1)
        good = np.isfinite(err[np.arange(len(road)), road])
        self.point_road = np.where(good, road, -1)
        self.point_t = t[np.arange(len(road)), road]
        self.point_side = np.where(lat[np.arange(len(road)), road] >= 0, 1, -1)
        lo = cfg.crosswalk_distance_m + cfg.midblock_end_clearance_m
        self.point_midblock = good & (self.point_t > lo) & (self.point_t < lens[road] - lo)

    def _prop_stations(self, town: Town) -> dict[tuple[int, int], np.ndarray]:
        """Sorted t of the lamps, trees and poles on each (road, side)."""
        out: dict[tuple[int, int], list[float]] = {}
        for prop in town.props:
            if prop.kind not in ("lamp", "tree", "pole"):
                continue
            q = np.asarray(prop.position)
            for k, r in enumerate(self.roads):
                rel = q - r.start
                t = float(rel @ r.direction)
                lat = float(rel @ right_of(r.direction))
                if 0 <= t <= r.length and self.half_road <= abs(lat) <= self.half_road + 3.5:
                    out.setdefault((k, 1 if lat >= 0 else -1), []).append(t)
        return {k: np.sort(v) for k, v in out.items()}

    def clear_of_props(self, road: int, t: float) -> bool:
        """Whether a crossing at (road, t) keeps clear of the roadside props on both sides."""
        for side in (1, -1):
            ts = self._props.get((road, side))
            if ts is not None and len(ts) and np.min(np.abs(ts - t)) < PROP_CLEARANCE_M:
                return False
        return True

    def clear_spot(self, road: int, t: float, search_m: float = 2.5) -> float | None:
        """The road position nearest to t (within ``search_m``) where a crossing keeps clear of the
        props, or None."""
        for dt in np.arange(0.0, search_m + 1e-9, 0.25):
            for cand in (t + dt, t - dt):
                if self.clear_of_props(road, cand):
                    return float(cand)
        return None

    def _crosswalk_triggers(self, cfg: PedestrianBehaviour) -> list[tuple[int, float, int, float, int]]:
        """(loop, s, road, t, side) where a walker reaches a crosswalk."""
        out = []
        c = cfg.crosswalk_distance_m
        for k, r in enumerate(self.roads):
            if r.length < 2 * c + 2.0:
                continue
            n = right_of(r.direction)
            for t in (c, r.length - c):
                for side in (1, -1):
                    for line, d in enumerate(cfg.walk_offsets_m):
                        xy = r.start + r.direction * t + n * side * (self.half_road + d)
                        loop, s = self.nearest(xy, line)
                        out.append((loop, s, k, t, side))
        return out

    def crossing(self, road: int, t: float, side: int, from_xy: np.ndarray, to_line: int) -> Crossing:
        """The crossing of ``road`` at t from ``side`` (starting at ``from_xy`` on a walking line)."""
        r = self.roads[road]
        t = float(np.clip(t + CROSSWALK_SPLIT_M * side, 0.0, r.length))
        n = right_of(r.direction)
        base = r.start + r.direction * t
        kerb = self.half_road + self.cfg.kerb_wait_offset_m
        far_line = base - n * side * (self.half_road + self.cfg.walk_offsets_m[to_line])
        loop, s = self.nearest(far_line, to_line)
        far_xy, _ = self.pose(np.array([loop]), np.array([s]))  # exactly where the walk resumes
        pts = np.stack([np.asarray(from_xy, dtype=float), base + n * side * kerb, base - n * side * kerb, far_xy[0]])
        (fl, fs), (bl, bs) = self._lane_s(road, t)
        return Crossing(road, t, side, pts, loop, s, ((fl, fs), (bl, bs)))
