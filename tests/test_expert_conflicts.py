"""The expert's right of way against traffic, with exact swept footprints: it yields to a vehicle whose
way crosses its own by stopping outside that vehicle's swept path (or goes on when it cannot stop
there any more), follows leaders instead of yielding to them, is not stopped by a car waiting beside
the path it will actually drive (the straight box along its heading would), passes people standing
at the kerb, creeps past a standing car only when its swept body clears it, and breaks a standoff
with a vehicle that waits for it while it waits for the vehicle."""

import gymnasium as gym
import numpy as np
import pybullet as p
import pytest

import vtg_gym  # noqa: F401
from vtg_gym.expert import ExpertAgent, ExpertConfig
from vtg_gym.expert.conflicts import yield_limit
from vtg_gym.expert.junctions import route_junctions
from vtg_gym.expert.obstacles import obstacle_limit, sweep_limit
from vtg_gym.expert.paths import arrival_times, rollout, route_poses
from vtg_gym.traffic.base import Obstacle
from vtg_gym.traffic.kinds import register_traffic
from vtg_gym.vehicles.spec import MOTORCYCLE
from vtg_gym.collision import CollisionClass

CFG = ExpertConfig()
VEHICLE, PEDESTRIAN = CollisionClass.VEHICLE, CollisionClass.PEDESTRIAN
CAR_HALF = (2.25, 0.9)
TRAFFIC_LATERAL_MARGIN_M = 0.35  # VehicleBehaviour.lateral_margin_m: what a traffic vehicle keeps beside its path


class PolyRoute:
    """A stand-in for ``vtg_gym.routing.Route``: a polyline with arc length and headings."""

    def __init__(self, xy):
        self.xy = np.asarray(xy, float)
        seg = np.diff(self.xy, axis=0)
        self.s = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
        yaw = np.arctan2(seg[:, 1], seg[:, 0])
        self.yaw = np.concatenate([yaw, yaw[-1:]])

    @property
    def length(self):
        return float(self.s[-1])

    @property
    def goal(self):
        return self.xy[-1]

    def index_at(self, s):
        return int(min(np.searchsorted(self.s, s), len(self.s) - 1))


def turn_route(start, heading, before, radius, angle, after, step=0.5):
    """Straight ``before`` m, an arc of ``radius`` turning ``angle`` rad (left positive), straight ``after``."""
    p0, h = np.asarray(start, float), heading
    pts = [p0 + d * np.array([np.cos(h), np.sin(h)]) for d in np.arange(0.0, before, step)]
    p1 = p0 + before * np.array([np.cos(h), np.sin(h)])
    sign = np.sign(angle)
    centre = p1 + sign * radius * np.array([-np.sin(h), np.cos(h)])
    n = max(int(abs(angle) * radius / step), 1)
    for k in range(n):
        a = h + angle * k / n
        pts.append(centre - sign * radius * np.array([-np.sin(a), np.cos(a)]))
    h2 = h + angle
    p2 = centre - sign * radius * np.array([-np.sin(h2), np.cos(h2)])
    pts += [p2 + d * np.array([np.cos(h2), np.sin(h2)]) for d in np.arange(0.0, after + 1e-9, step)]
    return PolyRoute(np.array(pts))


STRAIGHT = PolyRoute(np.stack([np.arange(0.0, 120.0, 0.5), np.zeros(240)], axis=1))


def line_path(start, heading, length, step=1.0):
    d = np.arange(0.0, length + 1e-9, step)
    return tuple(map(tuple, (np.asarray(start) + d[:, None] * np.array([np.cos(heading), np.sin(heading)])).tolist()))


def vehicle(xy, heading, speed, path_length=40.0):
    vel = (speed * np.cos(heading), speed * np.sin(heading))
    return Obstacle(VEHICLE, tuple(xy), heading, vel, 4.5, 1.8, line_path(xy, heading, path_length) if path_length else ())


def yield_on_straight(obstacles, speed):
    centres, yaws, dist = route_poses(STRAIGHT, 0.0, CFG.conflict_window_m)
    return yield_limit(centres, yaws, dist, np.full(len(dist), 11.1), speed, *CAR_HALF, obstacles, CFG)


def test_yields_to_a_crossing_vehicle_outside_its_swept_path_and_only_when_it_can_stop_there():
    # The ego drives east at 8 m/s; a vehicle comes from the south towards x = 25 at 5 m/s.
    crossing = vehicle((25.0, -14.0), np.pi / 2, 5.0)
    lim = yield_on_straight([crossing], 8.0)
    assert np.isfinite(lim.speed_m_s) and lim.blocker is crossing
    stop_front = lim.distance_m - CFG.yield_gap_m + CAR_HALF[0]  # where the ego's front stops
    assert stop_front < 25.0 - 0.9 - TRAFFIC_LATERAL_MARGIN_M  # outside the crossing vehicle's swept path
    # Just granted and starting from standstill: it will be in the way a while; yield too.
    assert np.isfinite(yield_on_straight([vehicle((25.0, -8.0), np.pi / 2, 0.0)], 8.0).speed_m_s)
    # Through long before we get there, or far away yet: no conflict.
    assert yield_on_straight([vehicle((25.0, -3.0), np.pi / 2, 11.0)], 3.0).speed_m_s == np.inf
    assert yield_on_straight([vehicle((25.0, -75.0), np.pi / 2, 5.0, path_length=100.0)], 8.0).speed_m_s == np.inf
    # Its way ends before our lane (it holds no grant for the junction): no conflict.
    assert yield_on_straight([vehicle((25.0, -14.0), np.pi / 2, 5.0, path_length=9.0)], 8.0).speed_m_s == np.inf
    # Too close to stop before its way at 11 m/s: go on (it waits for an ego in its path).
    assert yield_on_straight([vehicle((9.0, -6.0), np.pi / 2, 3.0)], 11.0).speed_m_s == np.inf
    # Leaders and followers on our own lane are followed (or follow us), not yielded to.
    assert yield_on_straight([vehicle((20.0, 0.0), 0.0, 8.0)], 8.0).speed_m_s == np.inf
    assert yield_on_straight([vehicle((-10.0, 0.0), 0.0, 10.0)], 8.0).speed_m_s == np.inf
    # Without a known way ahead the vehicle is left to the corridor prediction (obstacle_limit).
    assert yield_on_straight([vehicle((25.0, -14.0), np.pi / 2, 5.0, path_length=0.0)], 8.0).speed_m_s == np.inf


def test_a_car_waiting_beside_the_intended_turn_does_not_stop_the_ego():
    """Half-way round a right turn (Town01's east -> south at (220, 100)), the motorcycle points at a
    car waiting at the stop line of the oncoming lane. A box straight along its heading would stop
    it there (and that car waited for it); the swept footprint along the path it will drive does not.
    A car standing on that path still stops it."""
    route = turn_route((180.0, 98.25), 0.0, 30.0, 8.25, -np.pi / 2, 30.0)
    spec = MOTORCYCLE
    pos, yaw = np.array([218.1, 91.8]), -1.24
    fwd = np.array([np.cos(yaw), np.sin(yaw)])
    waiting = Obstacle(VEHICLE, (221.8, 87.5), np.pi / 2, (0.0, 0.0), 4.9, 2.0)
    # the premise: it is in the box 5 m straight ahead of the motorcycle's heading, as the expert's
    # old safety box tested it (extents across and along that heading, 0.3 m margin)
    rel = np.asarray(waiting.position) - (pos + fwd * spec.length_m / 2)
    along, across = float(rel @ fwd), float(rel @ np.array([-fwd[1], fwd[0]]))
    rel_yaw = waiting.yaw - yaw
    lat_ext = 2.45 * abs(np.sin(rel_yaw)) + 1.0 * abs(np.cos(rel_yaw))
    lon_ext = 2.45 * abs(np.cos(rel_yaw)) + 1.0 * abs(np.sin(rel_yaw))
    assert -0.5 < along - lon_ext < 5.0 and abs(across) - lat_ext < spec.width_m / 2 + 0.3
    rear = pos - fwd * spec.wheelbase_m / 2
    s_rear = float(route.s[np.argmin(np.hypot(*(route.xy - rear).T))])
    look = (CFG.lookahead_min_m, CFG.lookahead_gain_s, CFG.lookahead_max_m)
    c, y, d = rollout(route, rear, yaw, s_rear, 0.0, spec.wheelbase_m, spec.max_steer_rad, look, CFG.sweep_min_m)
    t = arrival_times(d, 0.0, CFG.arrival_accel_m_s2, 11.1)
    assert sweep_limit(c, y, d, t, 2.2, 1.04, 0.0, [waiting], CFG).speed_m_s == np.inf
    on_path = Obstacle(VEHICLE, (218.25, 85.0), -np.pi / 2, (0.0, 0.0), 4.5, 1.8)
    assert sweep_limit(c, y, d, t, 2.2, 1.04, 0.0, [on_path], CFG).speed_m_s < 3.0


def test_a_person_standing_at_the_kerb_is_passed_a_person_stepping_out_is_not():
    kerb = (30.0, -(1.75 + 0.4))  # waiting 0.4 m inside the sidewalk beside our lane
    standing = Obstacle(PEDESTRIAN, kerb, np.pi / 2, (0.0, 0.0), 0.3, 0.5)
    walking = Obstacle(PEDESTRIAN, kerb, np.pi / 2, (0.0, 1.3), 0.3, 0.5)
    assert obstacle_limit(STRAIGHT, 5.0, 3.0, 4.5, 1.8, [standing], CFG).speed_m_s == np.inf
    stepping_out = obstacle_limit(STRAIGHT, 5.0, 3.0, 4.5, 1.8, [walking], CFG)
    assert np.isfinite(stepping_out.speed_m_s) and stepping_out.blocker is walking


def test_creeps_past_a_standing_car_only_where_its_swept_body_clears_it():
    """Turning left (Town01's south -> west at (110, 200)) past a car that stands in the crossing
    lane with its nose short of the route: on a straight road the same room beside the route is
    enough to creep by, but the turning car's body would sweep into it."""
    turn = turn_route((111.75, 150.0), np.pi / 2, 40.0, 11.75, np.pi / 2, 30.0)
    s0 = 30.0
    standing = Obstacle(VEHICLE, (103.4, 198.25), 0.0, (0.0, 0.0), 4.5, 1.8)
    lim = obstacle_limit(turn, s0, 0.0, 4.5, 1.8, [standing], CFG)
    assert lim.speed_m_s != pytest.approx(CFG.creep_speed_kmh / 3.6)  # no creeping by: it waits
    # the same clearance beside a straight route: creep by
    i = STRAIGHT.index_at(s0 + 12.0)
    beside = Obstacle(VEHICLE, (float(STRAIGHT.xy[i, 0]), 0.9 + 0.4 + 0.9), 0.0, (0.0, 0.0), 4.5, 1.8)
    assert obstacle_limit(STRAIGHT, s0, 0.0, 4.5, 1.8, [beside], CFG).speed_m_s == pytest.approx(CFG.creep_speed_kmh / 3.6)


class StandoffTraffic:
    """Test traffic: a car inside the junction ahead, waiting to turn across the ego's lane: its way
    crosses the route, its body is clear of it; like a traffic vehicle it waits while the ego is
    near its way, and once the ego has passed it turns away. Alone, the ego waited for it at the
    junction until the time limit while it waited for the ego."""

    instances = []

    def __init__(self, client, town, density=0.0):
        self.client, self.body, self.body_classes = client, None, {}
        self.pos, self.yaw, self.path, self.vel = np.zeros(2), 0.0, (), np.zeros(2)
        self.waited_s, self.gone = 0.0, False
        StandoffTraffic.instances.append(self)

    def set_ego_vehicle(self, spec):
        pass

    def set_camera(self, camera):
        pass

    def configure(self, xy, yaw, path):
        if self.body is not None:
            p.removeBody(self.body, physicsClientId=self.client)
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=[2.25, 0.9, 0.9], physicsClientId=self.client)
        q = p.getQuaternionFromEuler([0, 0, yaw])
        self.body = p.createMultiBody(0, shape, basePosition=[xy[0], xy[1], 0.9], baseOrientation=q,
                                      physicsClientId=self.client)
        self.body_classes = {self.body: VEHICLE}
        self.pos, self.yaw, self.path, self.gone = np.array(xy, float), float(yaw), tuple(path), False

    def reset(self, rng, ego_xy, ego_yaw, ego_path):
        pass

    def tick(self, dt, ego_xy, ego_yaw, ego_speed):
        if self.body is None or self.gone:
            return
        if self._passed(ego_xy):  # the ego is through: it turns away (parked far off)
            self.gone = True
            self.pos = np.array([1e4, 1e4])
            p.resetBasePositionAndOrientation(self.body, [1e4, 1e4, 0.9], [0, 0, 0, 1], physicsClientId=self.client)
        else:
            self.waited_s += dt  # it yields to the ego, which is coming into its way

    def _passed(self, ego_xy):
        return float((np.asarray(ego_xy)[:2] - self.pos) @ self.forward_of_ego) > 8.0

    def obstacles(self):
        if self.body is None or self.gone:
            return []
        return [Obstacle(VEHICLE, tuple(self.pos), self.yaw, (0.0, 0.0), 4.5, 1.8, self.path)]

    def close(self):
        pass


register_traffic("standoff_test", StandoffTraffic)


def test_deadlock_breaker_resolves_a_standoff_with_a_vehicle_that_waits_for_the_ego():
    env = gym.make("vtg_gym/Drive-v0", traffic="standoff_test", camera_enabled=False, route_length_m=(120.0, 220.0))
    try:
        base = env.unwrapped
        for seed in range(300):
            env.reset(seed=seed)
            route = base.route
            spans = route_junctions(route, base.town.graph)
            if spans and 25.0 < spans[0].s_start < 70.0 and route.length > spans[0].s_end + 40.0:
                i0, i1 = route.index_at(spans[0].s_start), route.index_at(spans[0].s_end)
                if abs(float(route.yaw[i1] - route.yaw[i0])) < 0.05:  # straight through
                    break
        else:
            raise AssertionError("no straight-through route found")
        span = spans[0]
        i = route.index_at(span.s_start + 0.4 * (span.s_end - span.s_start))
        t = np.array([np.cos(route.yaw[i]), np.sin(route.yaw[i])])
        n = np.array([-t[1], t[0]])
        # oncoming lane (3.5 m to our left), angled 0.5 rad into its left turn: its way crosses our lane
        yaw = float(route.yaw[i]) + np.pi + 0.5
        xy = route.xy[i] + 3.5 * n
        heading = np.array([np.cos(yaw), np.sin(yaw)])
        path = [xy + d * heading for d in np.arange(0.0, 12.0, 1.0)]
        traffic = base.world.traffic
        traffic.configure(xy, yaw, path)
        traffic.forward_of_ego = t
        agent = ExpertAgent()
        agent.reset(env)
        infos, decisions = [], []
        for _ in range(15 * 40):
            _, _, term, trunc, info = env.step(agent.act(None, None))
            infos.append(info)
            decisions.append(agent.last)
            if term or trunc or info["route_progress_m"] > span.s_end + 15.0:
                break
        assert all(x["collision"] == "none" for x in infos)
        assert infos[-1]["route_progress_m"] > span.s_end + 15.0, "the ego never got through the standoff"
        run, stood = 0, 0
        for x in infos:
            run = run + 1 if x["speed"] < CFG.standing_speed_m_s else 0
            stood = max(stood, run)
        stood *= base.config.dt
        assert stood >= CFG.deadlock_wait_s  # it did yield first ...
        assert any(d.deadlock_breaker for d in decisions)  # ... then broke the standoff
    finally:
        env.close()
