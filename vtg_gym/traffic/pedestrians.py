"""Pedestrians: walking the sidewalks' loops and crossing roads.

Walkers move along their walking line at their own speed, keeping ``min_spacing_m`` to the one ahead.
A walker reaching a crosswalk crosses there with ``junction_cross_probability``; any walker beside a
straight stretch of road starts a mid-block crossing at ``midblock_per_min``.

Crossings in front of the ego (the paper's "stopping for pedestrians" case): at
``ego_crossings_per_min * density`` attempts per minute of driving, a walker on the sidewalk of the
road ahead of the ego (or the road a junction leads it onto) walks to the kerb and waits there for
the ego. It steps out once the ego is near enough to meet it in its path, but never when the ego is
closer than its stopping distance (``CrossingSafety.ego_stopping_distance``) or traffic is coming;
if the ego stops, turns off or is already too close, it crosses like anyone else.

A crossing has four phases: to the kerb, wait, across the road, on to the far walking line. A
pedestrian leaves the kerb only when every vehicle that could reach the crossing can still stop
before it (or has passed it) and the ego is not close; once on the road they yield to nothing, and
traffic vehicles wait before the crossing until they are off it. After ``wait_timeout_s`` at the kerb
they give up and walk on.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Callable

import numpy as np

from vtg_gym.traffic import obb
from vtg_gym.traffic.config import CrossingSafety, PedestrianBehaviour, SpawnRules
from vtg_gym.traffic.network import LaneNetwork
from vtg_gym.traffic.sidewalks import Crossing, SidewalkNetwork

HALF_DEPTH_M = 0.15  # footprint of a person: 0.3 m front to back ...
HALF_WIDTH_M = 0.25  # ... and 0.5 m shoulder to shoulder
UPSTREAM_REACH_M = 90.0


class Mode(IntEnum):
    WALK = 0
    TO_KERB = 1
    WAIT = 2
    CROSS = 3  # on the road: the only phase off the sidewalk
    FROM_KERB = 4


@dataclass
class Trip:
    """A pedestrian's crossing in progress: the polyline, the segment being walked and how far."""

    crossing: Crossing
    segment: int = 0
    along: float = 0.0
    waited_s: float = 0.0
    targeted: bool = False
    gave_up: bool = False
    back: tuple[int, float] = field(default=(0, 0.0))  # where to resume walking after giving up


class Crowd:
    """State arrays of ``n`` pedestrians."""

    def __init__(self, walks: SidewalkNetwork, net: LaneNetwork, behaviour: PedestrianBehaviour,
                 safety: CrossingSafety, n: int, density: float):
        self.walks = walks
        self.net = net
        self.cfg = behaviour
        self.safety = safety
        self.n = n
        self.density = density
        self.loop = np.zeros(n, dtype=np.int64)
        self.s = np.zeros(n)
        self.speed = np.ones(n)
        self.mode = np.zeros(n, dtype=np.int64)
        self.active = np.zeros(n, dtype=bool)
        self.xy = np.full((n, 2), 1e4)
        self.yaw = np.zeros(n)
        self.velocity = np.zeros((n, 2))
        self._walk_speed = np.zeros(n)
        self.trips: dict[int, Trip] = {}
        self.rng = np.random.default_rng(0)
        self.time_s = 0.0
        self.pending_until = -1.0  # an ego-targeted crossing is looked for until then
        self.counts = {"junction": 0, "midblock": 0, "ego": 0, "ego_stepped_out": 0, "gave_up": 0}
        self._trig_info = [(x[2], x[3], x[4]) for x in walks.crosswalks]

    # -- episode -------------------------------------------------------------------------------------
    def reset(self, rng: np.random.Generator, ego_xy: np.ndarray, spawn: SpawnRules, allowed=None) -> None:
        """Place everyone walking on a random walking line, apart and away from the ego (and where
        ``allowed(xy, radius)`` accepts, if given)."""
        self.rng = rng
        w = self.walks
        self.active[:] = False
        self.mode[:] = Mode.WALK
        self.trips.clear()
        self.time_s = 0.0
        self.pending_until = -1.0
        self.counts = dict.fromkeys(self.counts, 0)
        self.xy[:] = 1e4
        p = w.loop_length / w.loop_length.sum()
        lo, hi = self.cfg.walk_speed_m_s
        for i in range(self.n):
            for _ in range(50):
                loop = int(rng.choice(len(p), p=p))
                s = float(rng.uniform(0.0, w.loop_length[loop]))
                xy, _ = w.pose(np.array([loop]), np.array([s]))
                if np.linalg.norm(xy[0] - ego_xy) < spawn.ego_clearance_m:
                    continue
                if self.active.any() and np.linalg.norm(self.xy[self.active] - xy[0], axis=1).min() < 1.5:
                    continue
                if allowed is not None and not allowed(xy[0], 1.0):
                    continue
                self.active[i], self.loop[i], self.s[i] = True, loop, s
                self.speed[i] = rng.uniform(lo, hi)
                self.xy[i] = xy[0]
                break
        self._walk_pose()

    # -- views for the vehicles ------------------------------------------------------------------------
    def on_road(self) -> obb.Footprints:
        """Footprints of the pedestrians crossing a road now."""
        k = np.flatnonzero(self.active & (self.mode == Mode.CROSS))
        return obb.Footprints(self.xy[k], self.yaw[k], HALF_DEPTH_M, HALF_WIDTH_M, self.velocity[k])

    def crossings_in_use(self) -> list[tuple[int, float]]:
        """(lane, s) of every crossing someone is walking across now."""
        out = []
        for i, trip in self.trips.items():
            if self.mode[i] == Mode.CROSS:
                out.extend(trip.crossing.lanes)
        return out

    # -- one tick ------------------------------------------------------------------------------------
    def step(self, dt: float, vehicles, ego: obb.Footprints, ego_speed: float,
             ego_lane: Callable[[], tuple[int, float] | None]) -> None:
        """Advance everyone by dt. ``vehicles``: the ``VehicleFleet`` (for the crossing checks);
        ``ego_lane()``: the ego's (lane, s) when it is on a road lane, else None (asked only when needed)."""
        self.time_s += dt
        walking = np.flatnonzero(self.active & (self.mode == Mode.WALK))
        s_old = self.s.copy()
        self._walk(dt, walking)
        self._maybe_start_crossings(dt, walking, s_old, vehicles, ego, ego_speed, ego_lane)
        for i in sorted(self.trips):
            self._advance_trip(i, dt, vehicles, ego, ego_speed)
        self._walk_pose()

    def _walk(self, dt: float, walking: np.ndarray) -> None:
        if len(walking) == 0:
            return
        w = self.walks
        loop = self.loop[walking]
        length = w.loop_length[loop]
        sigma = np.mod(self.s[walking] * w.loop_dir[loop], length)  # position in the walking direction
        order = np.lexsort((sigma, loop))
        lo, sg, ln = loop[order], sigma[order], length[order]
        nxt = np.roll(np.arange(len(order)), -1)
        same = lo[nxt] == lo
        # The next walker on the same loop (the first one wraps to the loop's first walker).
        first = np.flatnonzero(np.concatenate([[True], lo[1:] != lo[:-1]]))
        group_first = first[np.searchsorted(first, np.arange(len(order)), side="right") - 1]
        ahead = np.where(same, nxt, group_first)
        gap = np.mod(sg[ahead] - sg, ln)
        gap = np.where(ahead == np.arange(len(order)), np.inf, gap)
        v = self.speed[walking][order] * np.clip((gap - self.cfg.min_spacing_m) / 1.0, 0.0, 1.0)
        idx = walking[order]
        self.s[idx] = np.mod(self.s[idx] + w.loop_dir[lo] * v * dt, ln)
        self._walk_speed[:] = 0.0
        self._walk_speed[idx] = v

    def _walk_pose(self) -> None:
        k = np.flatnonzero(self.active & (self.mode == Mode.WALK))
        if len(k) == 0:
            return
        xy, yaw = self.walks.pose(self.loop[k], self.s[k])
        d = self.walks.loop_dir[self.loop[k]]
        yaw = np.where(d > 0, yaw, yaw + np.pi)
        self.xy[k], self.yaw[k] = xy, yaw
        v = self._walk_speed[k]
        self.velocity[k] = np.stack([np.cos(yaw), np.sin(yaw)], axis=1) * v[:, None]

    # -- starting crossings ----------------------------------------------------------------------------
    def _maybe_start_crossings(self, dt, walking, s_old, vehicles, ego, ego_speed, ego_lane) -> None:
        if len(walking) == 0:
            return
        w, cfg = self.walks, self.cfg
        # 1. Crosswalks reached this tick (walkers move less than a ring spacing per tick).
        k_old = w.point_index(self.loop[walking], s_old[walking])
        k_new = w.point_index(self.loop[walking], self.s[walking])
        trig = w.point_trigger[k_new]
        hit = np.flatnonzero((k_new != k_old) & (trig >= 0))
        if len(hit):
            draws = self.rng.random(len(hit))
            for r, u in zip(hit, draws):
                i = int(walking[r])
                if u >= cfg.junction_cross_probability:
                    continue
                road, t, side = self._trig_info[int(trig[r])]
                if self._start_trip(i, self._crossing(i, road, t, side)):
                    self.counts["junction"] += 1
        # 2. Spontaneous mid-block crossings.
        draws = self.rng.random(len(walking))
        p = cfg.midblock_per_min / 60.0 * dt
        for r in np.flatnonzero(draws < p):
            i = walking[r]
            if self.mode[i] != Mode.WALK:
                continue
            k = int(k_new[r])
            if not w.point_midblock[k]:
                continue
            t = w.clear_spot(int(w.point_road[k]), float(w.point_t[k]))
            road, side = int(w.point_road[k]), int(w.point_side[k])
            if t is not None and self._start_trip(int(i), self._crossing(int(i), road, t, side)):
                self.counts["midblock"] += 1
        # 3. A crossing in front of the ego.
        self._ego_targeted(dt, vehicles, ego, ego_speed, ego_lane)

    def _ego_targeted(self, dt, vehicles, ego, ego_speed, ego_lane) -> None:
        """Now and then send a walker on the ego's road ahead of it to the kerb, to step out in
        front of the ego when it comes near (see ``_ego_window``)."""
        cfg = self.cfg
        rate = cfg.ego_crossings_per_min * self.density / 60.0
        if rate <= 0:
            return
        moving = ego_speed >= cfg.ego_min_speed_m_s
        if self.pending_until < self.time_s and moving and self.rng.random() < rate * dt:
            self.pending_until = self.time_s + cfg.ego_crossing_patience_s
        if self.pending_until < self.time_s or not moving or any(tr.targeted for tr in self.trips.values()):
            return
        where = ego_lane()
        if where is None:
            return
        w, net = self.walks, self.net
        lane, s_ego = where
        if net.is_connector[lane]:  # in a junction: the road it leads onto, s counted from that road lane's start
            s_ego -= net.length[lane]
            lane = int(net.successors[lane][0])
        road = int(net.lane_road[lane])
        sign = 1.0 if net.lane_forward[lane] else -1.0
        front_t = net.road_t(lane, s_ego) + sign * float(ego.half_l[0])
        walking = np.flatnonzero(self.active & (self.mode == Mode.WALK))
        if len(walking) == 0:
            return
        k = w.point_index(self.loop[walking], self.s[walking])
        ok = w.point_midblock[k] & (w.point_road[k] == road)
        if not ok.any():
            return
        ahead = sign * (w.point_t[k] - front_t)
        # The walker must reach the kerb before the ego reaches the nearest distance it may step out at.
        line_offset = np.asarray(cfg.walk_offsets_m)[w.loop_line[self.loop[walking]]]
        to_kerb = (line_offset - cfg.kerb_wait_offset_m) / self.speed[walking]
        lo = self.safety.ego_stopping_distance(ego_speed) + ego_speed * to_kerb
        ok &= (ahead >= lo) & (ahead <= lo + cfg.ego_crossing_window_m)
        cand, cand_k = walking[ok], k[ok]
        if len(cand) == 0:
            return
        j = int(self.rng.integers(len(cand)))
        i, kk = int(cand[j]), int(cand_k[j])
        t = w.clear_spot(road, float(w.point_t[kk]))
        if t is None:
            return
        self._start_trip(i, self._crossing(i, road, t, int(w.point_side[kk])), targeted=True)
        self.counts["ego"] += 1
        self.pending_until = -1.0

    def _ego_window(self, i: int, trip: Trip, ego: obb.Footprints, ego_speed: float) -> str:
        """For a walker waiting at the kerb to step out in front of the ego: "early" while the ego is
        too far to meet it in its path, "now" when it is not too close to stop, "missed" once it is
        past or gone (then the walker crosses like anyone else)."""
        if len(ego) == 0 or ego_speed < self.cfg.ego_min_speed_m_s:
            return "missed"
        heading = np.array([np.cos(ego.yaw[0]), np.sin(ego.yaw[0])])
        c = trip.crossing
        line = 0.5 * (c.points[1] + c.points[2])
        d = float((line - ego.centre[0]) @ heading) - float(ego.half_l[0])  # ego front to the crossing
        if d < self.safety.ego_stopping_distance(ego_speed):
            return "missed"
        # When will the walker be in the ego's path? The ego's lane is the first one from the near kerb.
        lateral = float((c.points[1] - ego.centre[0]) @ np.array([-heading[1], heading[0]]))
        near_side = lateral < 0  # the walker waits on the ego's right
        into_path = self.cfg.kerb_wait_offset_m + 0.6 + (0.0 if near_side else self.net.lane_width)
        arrive = ego_speed * into_path / max(self.speed[i], 0.1)  # where the ego is when the walker is in its path
        latest = max(arrive, self.safety.ego_stopping_distance(ego_speed)) + self.cfg.ego_step_out_window_m
        return "now" if d <= latest else "early"

    def start_crossing(self, i: int, road: int, t: float, side: int) -> Trip:
        """Send pedestrian i across ``road`` at t from ``side`` now (for scripted scenarios and tests)."""
        self._start_trip(i, self._crossing(i, road, t, side))
        return self.trips[i]

    def _crossing(self, i: int, road: int, t: float, side: int) -> Crossing:
        to_line = int(self.rng.integers(len(self.cfg.walk_offsets_m)))
        return self.walks.crossing(road, t, side, self.xy[i], to_line)

    def _start_trip(self, i: int, crossing: Crossing, targeted: bool = False) -> bool:
        self.trips[i] = Trip(crossing, targeted=targeted, back=(int(self.loop[i]), float(self.s[i])))
        self.mode[i] = Mode.TO_KERB
        return True

    # -- crossing phases -------------------------------------------------------------------------------
    def _advance_trip(self, i: int, dt: float, vehicles, ego, ego_speed) -> None:
        trip = self.trips[i]
        mode = Mode(int(self.mode[i]))
        if mode == Mode.WAIT:
            self.velocity[i] = 0.0
            if trip.targeted:
                when = self._ego_window(i, trip, ego, ego_speed)
                if when == "missed":
                    trip.targeted = False  # cross like anyone else
                go = when == "now" and self.safe_to_cross(trip.crossing, vehicles, ego, ego_speed)
                if go:
                    self.counts["ego_stepped_out"] += 1
            else:
                go = self.safe_to_cross(trip.crossing, vehicles, ego, ego_speed)
            if go:
                self.mode[i] = Mode.CROSS
                trip.segment, trip.along = 1, 0.0
            else:
                trip.waited_s += dt
                if trip.waited_s > self.cfg.wait_timeout_s:  # give up: back to the walking line
                    self.counts["gave_up"] += 1
                    trip.gave_up = True
                    c = trip.crossing
                    back_xy, _ = self.walks.pose(np.array([trip.back[0]]), np.array([trip.back[1]]))
                    pts = c.points.copy()
                    pts[2], pts[3] = c.points[1], back_xy[0]
                    trip.crossing = Crossing(c.road, c.t, c.side, pts, trip.back[0], trip.back[1], c.lanes)
                    trip.segment, trip.along = 2, 0.0
                    self.mode[i] = Mode.FROM_KERB
            return
        pts = trip.crossing.points
        a, b = pts[trip.segment], pts[trip.segment + 1]
        seg = b - a
        length = float(np.hypot(*seg))
        trip.along += self.speed[i] * dt
        heading = np.arctan2(seg[1], seg[0]) if length > 1e-6 else self.yaw[i]
        self.yaw[i] = heading
        self.velocity[i] = np.array([np.cos(heading), np.sin(heading)]) * self.speed[i]
        if trip.along < length:
            self.xy[i] = a + seg * (trip.along / length)
            return
        self.xy[i] = b
        if mode == Mode.TO_KERB:
            self.mode[i] = Mode.WAIT
            self.velocity[i] = 0.0
        elif mode == Mode.CROSS:
            self.mode[i] = Mode.FROM_KERB
            trip.segment, trip.along = 2, 0.0
        else:  # FROM_KERB done: walk on from the far (or, after giving up, the same) walking line
            self.mode[i] = Mode.WALK
            self.loop[i], self.s[i] = trip.crossing.to_loop, trip.crossing.to_s
            del self.trips[i]

    def safe_to_cross(self, crossing: Crossing, vehicles, ego: obb.Footprints, ego_speed: float) -> bool:
        """Whether every vehicle that could reach the crossing can stop before it or has passed it,
        and the ego vehicle is neither close nor approaching within its stopping distance."""
        sf = self.safety
        kerb_a, kerb_b = crossing.points[1], crossing.points[2]
        if len(ego):
            seg = np.linspace(kerb_a, kerb_b, 9)
            d = float(ego.distance_to(seg)[0].min())
            if d < sf.ego_near_m:
                return False
            mid = 0.5 * (kerb_a + kerb_b)
            heading = np.array([np.cos(ego.yaw[0]), np.sin(ego.yaw[0])])
            if float((mid - ego.centre[0]) @ heading) > 0 and d < sf.ego_stopping_distance(ego_speed):
                return False
        act = vehicles.active
        lane0 = vehicles.plan[:, 0]
        front = vehicles.s + vehicles.length / 2
        clearance = vehicles.cfg.crossing_clearance_m
        for lane, s in crossing.lanes:
            for up, offset in self.net.upstream(lane, s, UPSTREAM_REACH_M):
                on = act & (lane0 == up)
                if not on.any():
                    continue
                dist = offset - front[on]  # front to crossing line [m]
                v = vehicles.v[on]
                stop = v * v / (2.0 * sf.traffic_decel_m_s2) + clearance + 1.0
                ahead_bad = (dist >= 0) & (dist < stop)
                on_it = (dist < 0) & (-dist < vehicles.length[on] + 1.0)
                if np.any(ahead_bad | on_it):
                    return False
        return True

