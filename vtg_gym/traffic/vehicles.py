"""Traffic vehicles: kinematic lane followers with IDM car following and junction reservations.

Each vehicle's state is a plan of four lanes (the one it is on and the next three, chosen at random
at every junction), its arc length ``s`` (of its centre) on the first, and its speed. Once per tick:

1. Vehicles first in line near a stop line ask the ``JunctionManager`` for their next connector.
2. Each vehicle samples its path ahead (``lookahead_m`` every ``lookahead_step_m``) and finds the
   first sample that comes within half its width plus ``lateral_margin_m`` of any footprint: other
   vehicles, the ego vehicle, pedestrians on the road. Virtual stopped leaders stand at the stop
   line of a connector it holds no grant for and before every crossing a pedestrian is using.
3. The Intelligent Driver Model gives the acceleration against the real leaders, with the free
   speed capped so that curved connectors are taken at ``sqrt(a_lat * R)``. Virtual leaders are
   not followed but stopped for: a vehicle cruises on until it needs ``comfort_decel_m_s2`` to stop
   before one, then brakes evenly (so a grant that comes in time costs no speed).
4. The step along the path never reaches the first obstacle sample (a hard guarantee behind IDM):
   vehicles never drive into anything that is in their path, the ego vehicle included.
"""

from __future__ import annotations

import numpy as np

from vtg_gym.traffic import obb
from vtg_gym.traffic.config import SpawnRules, VehicleBehaviour
from vtg_gym.traffic.junctions import SWEPT_HALF_WIDTH_M, ConnectorGeometry, JunctionManager
from vtg_gym.traffic.network import LaneNetwork

PLAN = 4  # lanes in a vehicle's plan
EGO_NEAR_JUNCTION_M = 45.0  # the ego can be in a connector's way only this close to its junction [m]
EGO_LOOKAHEAD_STEPS_S = (0.0, 0.75, 1.5, 2.25, 3.0)  # times at which the ego's predicted footprint is tested [s]
EGO_START_ACCEL_M_S2 = 1.0  # how fast a slow or standing ego may get going, for where it can be within 3 s [m/s^2]
EGO_ON_CONNECTOR_M = 1.5  # the ego is on a connector when its centre is this close to the connector's path [m]
EGO_ON_CONNECTOR_RAD = 0.7  # ... and its heading this close to the path's [rad]


class VehicleFleet:
    """State arrays of ``n`` vehicles of given lengths and widths [m]."""

    def __init__(self, net: LaneNetwork, geometry: ConnectorGeometry, behaviour: VehicleBehaviour,
                 length: np.ndarray, width: np.ndarray):
        self.net = net
        self.geo = geometry
        self.cfg = behaviour
        self.n = n = len(length)
        self.length = np.asarray(length, dtype=float)
        self.width = np.asarray(width, dtype=float)
        self.plan = np.zeros((n, PLAN), dtype=np.int64)
        self.s = np.zeros(n)
        self.v = np.zeros(n)
        self.v0 = np.ones(n)
        self.active = np.zeros(n, dtype=bool)
        self.xy = np.full((n, 2), 1e4)
        self.yaw = np.zeros(n)
        self.junctions = JunctionManager(geometry, net.length, net.node, n)
        k = int(round(behaviour.lookahead_m / behaviour.lookahead_step_m)) + 1
        self._steps = np.arange(k) * behaviour.lookahead_step_m
        self.rng = np.random.default_rng(0)
        self._blocked = np.zeros(len(net.length), dtype=bool)
        self.stop_gap = np.full(n, np.inf)  # front to the nearest virtual stopped leader, after the last tick [m]
        nodes = net.town.spec.nodes
        self._node_xy = np.array([nodes[name] for name in net.node], dtype=float)
        self._connectors_at: dict[str, list[int]] = {}
        for lane in np.flatnonzero(net.is_connector):
            self._connectors_at.setdefault(net.node[lane], []).append(int(lane))
        self._junction_xy = {name: np.asarray(nodes[name], dtype=float) for name in self._connectors_at}

    # -- episode -----------------------------------------------------------------------------------
    def reset(self, rng: np.random.Generator, ego: obb.Footprints, ego_path: np.ndarray, spawn: SpawnRules,
              allowed=None) -> None:
        """Place every vehicle on a random road lane (see ``SpawnRules``; ``allowed(xy, radius)``, if
        given, must also accept the place); those that find no free place in 50 tries stay inactive,
        parked far away."""
        self.rng = rng
        self.junctions.reset()
        self.active[:] = False
        self.xy[:] = 1e4
        self.v[:] = 0.0
        lanes = self.net.road_lane_ids
        usable = np.maximum(self.net.length[lanes] - spawn.lane_end_clearance_m - 5.0, 0.0)
        p = usable / usable.sum()
        placed: dict[int, list[tuple[float, float]]] = {}
        path = np.asarray(ego_path, dtype=float).reshape(-1, 2)
        lo_v, hi_v = self.cfg.desired_speed_m_s
        for i in range(self.n):
            half = self.length[i] / 2
            for _ in range(50):
                lane = int(lanes[rng.choice(len(lanes), p=p)])
                hi = self.net.length[lane] - spawn.lane_end_clearance_m
                s = float(rng.uniform(half + 2.0, max(hi, half + 2.0)))
                if any(abs(s - so) < half + ho + spawn.vehicle_gap_m for so, ho in placed.get(lane, [])):
                    continue
                xy, yaw = self.net.pose(np.array([lane]), np.array([s]))
                if np.linalg.norm(xy[0] - ego.centre[0]) < spawn.ego_clearance_m:
                    continue
                if len(path) and (obb.point_distance(path, xy[0], yaw[0], half, self.width[i] / 2).min()
                                  < spawn.path_clearance_m):
                    continue
                if allowed is not None and not allowed(xy[0], half):
                    continue
                placed.setdefault(lane, []).append((s, half))
                self.active[i] = True
                self.plan[i, 0], self.s[i] = lane, s
                for j in range(1, PLAN):
                    self.plan[i, j] = self._choose_next(int(self.plan[i, j - 1]))
                self.v0[i] = rng.uniform(lo_v, hi_v)
                self.v[i] = self.v0[i] * rng.uniform(0.6, 1.0)
                break
        self._update_pose()
        # Start no faster than each vehicle can stop for what is ahead of it.
        gap, _, _, self.stop_gap = self._leaders(ego, obb.Footprints.empty(), [])
        b = self.cfg.comfort_decel_m_s2
        self.v = np.minimum(self.v, np.sqrt(2.0 * b * np.maximum(gap - self.cfg.min_gap_m, 0.0)))
        self.v[~self.active] = 0.0

    def _choose_next(self, lane: int) -> int:
        succ = self.net.successors[lane]
        return int(succ[0]) if len(succ) == 1 else int(succ[self.rng.integers(len(succ))])

    def place(self, i: int, lane: int, s: float, speed: float, desired_speed: float) -> None:
        """Put vehicle i at (lane, s) with a speed and a desired speed (for scripted scenarios and tests)."""
        self.active[i] = True
        self.plan[i, 0], self.s[i], self.v[i], self.v0[i] = lane, s, speed, desired_speed
        for j in range(1, PLAN):
            self.plan[i, j] = self._choose_next(int(self.plan[i, j - 1]))
        self.junctions.held[i] = -1
        self.junctions.request[i] = -1
        self._update_pose()

    # -- state ---------------------------------------------------------------------------------------
    def _update_pose(self) -> None:
        a = self.active
        xy, yaw = self.net.pose(self.plan[a, 0], self.s[a])
        self.xy[a], self.yaw[a] = xy, yaw

    def footprints(self) -> obb.Footprints:
        """Footprints of the active vehicles (in the order of ``np.flatnonzero(self.active)``)."""
        a = self.active
        heading = np.stack([np.cos(self.yaw[a]), np.sin(self.yaw[a])], axis=1)
        return obb.Footprints(self.xy[a], self.yaw[a], self.length[a] / 2, self.width[a] / 2,
                              heading * self.v[a, None])

    def paths(self, length_m: float, step_m: float) -> list[np.ndarray]:
        """Per active vehicle (in the order of ``footprints``), its centre's way ahead along its plan:
        points every ``step_m`` from its centre, up to ``length_m`` or to where its front must stop
        (a virtual stopped leader: a connector it holds no grant for, a crossing in use) [m]."""
        act = np.flatnonzero(self.active)
        if len(act) == 0:
            return []
        cum = self._cumulative()[act]
        steps = np.arange(0.0, length_m + 1e-9, step_m)
        total = cum[:, -1] + self.net.length[self.plan[act, -1]]
        u = np.minimum(self.s[act, None] + steps[None, :], total[:, None] - 1e-6)
        j = (u[:, :, None] >= cum[:, None, 1:]).sum(-1)
        pts, _ = self.net.pose(self.plan[act[:, None], j], u - np.take_along_axis(cum, j, axis=1))
        n = np.maximum(1, (np.minimum(self.stop_gap[act], length_m) // step_m).astype(np.int64) + 1)
        return [pts[k, : n[k]] for k in range(len(act))]

    def _cumulative(self) -> np.ndarray:
        """(n, PLAN) distance from the start of each vehicle's current lane to the start of plan lane j."""
        lens = self.net.length[self.plan]
        return np.concatenate([np.zeros((self.n, 1)), np.cumsum(lens[:, :-1], axis=1)], axis=1)

    # -- one tick --------------------------------------------------------------------------------------
    def step(self, dt: float, ego: obb.Footprints, pedestrians: obb.Footprints,
             crossings: list[tuple[int, float]]) -> None:
        """Advance all vehicles by ``dt`` seconds. ``pedestrians``: footprints of people on the road;
        ``crossings``: (lane, s) of every crossing a pedestrian is using now."""
        if not self.active.any():
            return
        cfg = self.cfg
        self._junction_requests(ego, crossings)
        gap, interaction, v_cap, stop_gap = self._leaders(ego, pedestrians, crossings)
        v, v0 = self.v, np.minimum(self.v0, v_cap)
        free = 1.0 - (v / np.maximum(v0, 0.1)) ** cfg.delta
        acc = cfg.max_accel_m_s2 * (free - interaction)
        need = v * v / (2.0 * np.maximum(stop_gap - 0.2, 0.01))  # deceleration to stop before a virtual leader
        acc = np.where(need >= cfg.comfort_decel_m_s2, np.minimum(acc, -need), acc)
        acc = np.where(self.v0 < 0.1, -cfg.max_decel_m_s2, acc)  # told to stand still
        acc = np.clip(acc, -cfg.max_decel_m_s2, cfg.max_accel_m_s2)
        v_new = np.maximum(v + acc * dt, 0.0)
        ds = 0.5 * (v + v_new) * dt
        limit = np.maximum(gap - 0.05, 0.0)
        clamped = ds > limit
        ds = np.where(clamped, limit, ds)
        v_new = np.where(clamped, np.minimum(v_new, ds / dt), v_new)
        a = self.active
        self.s[a] += ds[a]
        self.v[a] = v_new[a]
        self.stop_gap = np.maximum(stop_gap - ds, 0.0)
        self._advance_lanes()
        self._update_pose()

    def _advance_lanes(self) -> None:
        over = np.flatnonzero(self.active & (self.s > self.net.length[self.plan[:, 0]]))
        while len(over):
            for i in over:  # in index order: the random choices are deterministic
                old = int(self.plan[i, 0])
                self.s[i] -= self.net.length[old]
                self.junctions.on_lane_change(i, float(self.net.length[old]))
                self.plan[i, :-1] = self.plan[i, 1:]
                self.plan[i, -1] = self._choose_next(int(self.plan[i, -2]))
            over = np.flatnonzero(self.active & (self.s > self.net.length[self.plan[:, 0]]))

    def _junction_requests(self, ego: obb.Footprints, crossings: list[tuple[int, float]]) -> None:
        net, cfg, jm = self.net, self.cfg, self.junctions
        act = np.flatnonzero(self.active)
        lane0 = self.plan[act, 0]
        # First in line on each lane: the largest s per lane.
        order = np.lexsort((self.s[act], lane0))
        last = np.ones(len(order), dtype=bool)
        last[:-1] = lane0[order][1:] != lane0[order][:-1]
        cand = act[order[last]]
        nxt = self.plan[cand, 1]
        to_end = net.length[self.plan[cand, 0]] - self.s[cand] - self.length[cand] / 2
        ask = net.is_connector[nxt] & (jm.held[cand] < 0)
        ask &= to_end < cfg.request_distance_m + self.v[cand] ** 2 / (2 * cfg.comfort_decel_m_s2)
        cand = cand[ask]
        requests = {int(i): int(c) for i, c in zip(cand, nxt[ask])}
        blocked = self._blocked
        blocked[:] = False
        if requests:
            rear = np.full(len(net.length), np.inf)
            np.minimum.at(rear, lane0, self.s[act] - self.length[act] / 2)
            ego_xy = ego.centre[0] if len(ego) else None
            claims = self._ego_claims(ego)
            for i, conn in requests.items():
                exit_lane = int(self.plan[i, 2])
                need = self.length[i] + cfg.exit_room_m
                if rear[exit_lane] < need:
                    blocked[conn] = True
                elif any(lane == exit_lane and c < need + cfg.crossing_clearance_m for lane, c in crossings):
                    blocked[conn] = True
                elif any(np.isfinite(self.geo.zone_end[c, conn]) and progress <= self.geo.zone_end[c, conn]
                         for c, progress in claims):
                    blocked[conn] = True  # the ego is on, or about to enter, a connector in its way
                elif ego_xy is not None and np.hypot(*(ego_xy - self._node_xy[conn])) < EGO_NEAR_JUNCTION_M:
                    # The ego is in the way if it is, or within EGO_LOOKAHEAD_S at its speed will be,
                    # near the connector's swept path or the exit lane: a vehicle that entered the
                    # junction in front of an arriving ego would have to stop in it, and both would wait.
                    xy, _ = net.pose(np.full(8, exit_lane), np.linspace(0.0, need, 8))
                    pts = np.concatenate([self.geo.path[conn], xy])
                    d = min(_shifted(ego, tau).distance_to(pts)[0].min() for tau in EGO_LOOKAHEAD_STEPS_S)
                    blocked[conn] = d < SWEPT_HALF_WIDTH_M + 0.3
        jm.update(self.s, requests, self.plan[:, 0], blocked)

    def _ego_claims(self, ego: obb.Footprints) -> list[tuple[int, float]]:
        """The connectors the ego counts as holding, with its progress along each (as in
        ``ConnectorGeometry.zone_end``; -inf where it has not reached it yet): those whose path its
        centre is on (near their start that is every way out of its lane), and those it can enter
        within the look-ahead from the end of the road lane it drives on, going at its speed or
        getting going at ``EGO_START_ACCEL_M_S2``."""
        if not len(ego):
            return []
        xy, yaw = ego.centre[0], float(ego.yaw[0])
        claims: list[tuple[int, float]] = []
        for node, conns in self._connectors_at.items():
            if np.hypot(*(xy - self._junction_xy[node])) > EGO_NEAR_JUNCTION_M:
                continue
            for c in conns:
                d = np.hypot(*(self.geo.path[c] - xy).T)
                k = int(np.argmin(d))
                err = abs((self.geo.path_yaw[c][k] - yaw + np.pi) % (2 * np.pi) - np.pi)
                if d[k] < EGO_ON_CONNECTOR_M and err < EGO_ON_CONNECTOR_RAD:
                    claims.append((c, float(self.geo.path_s[c][k])))
        where = self.net.locate(xy, yaw)
        if where is not None:
            lane, s = where
            speed = float(np.hypot(*ego.velocity[0]))
            t = EGO_LOOKAHEAD_STEPS_S[-1]
            reach = max(speed * t, 0.5 * EGO_START_ACCEL_M_S2 * t * t)
            if self.net.length[lane] - s - float(ego.half_l[0]) < reach:
                claims += [(int(c), -np.inf) for c in self.net.successors[lane] if self.net.is_connector[c]]
        return claims

    def _leaders(self, ego: obb.Footprints, pedestrians: obb.Footprints,
                 crossings: list[tuple[int, float]]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per vehicle: the free gap to the first thing in its path, virtual leaders included [m];
        the IDM interaction term, max over real leaders of (s*/s)^2; the speed cap from curves ahead
        [m/s]; and the gap to the nearest virtual leader [m]."""
        cfg, net = self.cfg, self.net
        n = self.n
        gap = np.full(n, np.inf)
        stop_gap = np.full(n, np.inf)
        inter = np.zeros(n)
        act = np.flatnonzero(self.active)
        if len(act) == 0:
            return gap, inter, np.full(n, np.inf), stop_gap
        cum = self._cumulative()
        front = self.s + self.length / 2
        u = front[act, None] + self._steps[None, :]  # (a, k) along the plan from the current lane's start
        total = cum[act, -1] + net.length[self.plan[act, -1]]
        u = np.minimum(u, total[:, None] - 1e-6)
        j = (u[:, :, None] >= cum[act, None, 1:]).sum(-1)
        rows = act[:, None]
        lane_k = self.plan[rows, j]
        s_k = u - cum[rows, j]
        pts, yaw_k = net.pose(lane_k, s_k)
        # Speed cap: be able to slow to each sample's limit at the comfortable deceleration.
        lim = net.speed_limit[lane_k]
        d_k = self._steps[None, :]
        v_cap = np.full(n, np.inf)
        v_cap[act] = np.minimum(np.sqrt(lim ** 2 + 2.0 * cfg.comfort_decel_m_s2 * d_k).min(axis=1),
                                net.speed_limit[self.plan[act, 0]])

        def add_stop(idx: np.ndarray, g: np.ndarray) -> None:
            np.minimum.at(stop_gap, idx, g)
            np.minimum.at(gap, idx, g)

        def add_leader(idx: np.ndarray, g: np.ndarray, v_lead: np.ndarray) -> None:
            vi = self.v[idx]
            s_star = cfg.min_gap_m + np.maximum(0.0, vi * cfg.time_headway_s + vi * (vi - v_lead)
                                                 / (2.0 * np.sqrt(cfg.max_accel_m_s2 * cfg.comfort_decel_m_s2)))
            term = (s_star / np.maximum(g, 0.1)) ** 2
            np.maximum.at(inter, idx, term)
            np.minimum.at(gap, idx, g)

        # Real obstacles: other vehicles, the ego, pedestrians on the road.
        mine = self.footprints()
        obs = obb.Footprints.concat([mine, ego, pedestrians])
        owner = np.concatenate([act, np.full(len(ego) + len(pedestrians), -1)])
        # Candidates: obstacles whose centre lies in the box around a vehicle's path samples, grown
        # by the largest reach that still counts (obstacle radius + half width + margin).
        grow = (self.width[act] / 2 + cfg.lateral_margin_m)[:, None] + (obs.half_l + obs.half_w)[None, :]
        lo, hi = pts.min(axis=1), pts.max(axis=1)  # (a, 2)
        cx, cy = obs.centre[None, :, 0], obs.centre[None, :, 1]
        cand = (cx > lo[:, 0:1] - grow) & (cx < hi[:, 0:1] + grow) & (cy > lo[:, 1:2] - grow) & (cy < hi[:, 1:2] + grow)
        cand &= owner[None, :] != act[:, None]
        ai, oj = np.nonzero(cand)
        if len(ai):
            d = obb.point_distance(pts[ai], obs.centre[oj, None, :], obs.yaw[oj, None], obs.half_l[oj, None],
                                   obs.half_w[oj, None])
            hit = d < (self.width[act[ai]] / 2 + cfg.lateral_margin_m)[:, None]
            anyhit = hit.any(axis=1)
            if anyhit.any():
                ai, oj, hit = ai[anyhit], oj[anyhit], hit[anyhit]
                k = hit.argmax(axis=1)
                g = np.maximum(k - 1, 0) * cfg.lookahead_step_m
                t = yaw_k[ai, k]
                v_lead = np.maximum(obs.velocity[oj, 0] * np.cos(t) + obs.velocity[oj, 1] * np.sin(t), 0.0)
                add_leader(act[ai], g, v_lead)
        # Virtual stopped leaders: stop lines of connectors without a grant, crossings in use.
        plan = self.plan[act]
        lane_j = plan[:, 1:]
        stop = net.is_connector[lane_j] & (self.junctions.held[act, None] != lane_j)
        g = np.where(stop, cum[act, 1:] - front[act, None] - cfg.stop_line_margin_m, np.inf).min(axis=1)
        if crossings:
            cl = np.array([c[0] for c in crossings])
            cs = np.array([c[1] for c in crossings])
            gc = cum[act][:, :, None] + cs[None, None, :] - front[act, None, None]
            ok = (plan[:, :, None] == cl[None, None, :]) & (gc > -0.5)
            g = np.minimum(g, np.where(ok, gc - cfg.crossing_clearance_m, np.inf).min(axis=(1, 2)))
        sel = g < cfg.lookahead_m
        if sel.any():
            add_stop(act[sel], np.maximum(g[sel], 0.0))
        return gap, inter, v_cap, stop_gap


def _shifted(fp: obb.Footprints, tau: float) -> obb.Footprints:
    """The footprints moved ``tau`` seconds ahead at their current velocity."""
    return obb.Footprints(fp.centre + fp.velocity * tau, fp.yaw, fp.half_l, fp.half_w, fp.velocity)
