"""The expert: drives both vehicles through noise, stops for a parked car and a crossing pedestrian."""

import gymnasium as gym
import numpy as np
import pybullet as p
import pytest

import vtg_gym  # noqa: F401
from vtg_gym.agent import check_agent, make_agent
from vtg_gym.expert import ExpertAgent, ExpertConfig
from vtg_gym.expert.obstacles import obstacle_limit
from vtg_gym.traffic.base import Obstacle
from vtg_gym.traffic.kinds import register_traffic
from vtg_gym.collision import CollisionClass
from vtg_gym.wrappers import AddNoise

SHORT = (120.0, 200.0)


def drive(env, agent, seed, max_steps=10_000):
    obs, info = env.reset(seed=seed)
    agent.reset(env)
    infos = []
    for _ in range(max_steps):
        obs, _, term, trunc, info = env.step(agent.act(obs, info))
        infos.append(info)
        if term or trunc:
            break
    return infos


@pytest.mark.parametrize("vehicle, town", [("car", "Town01"), ("motorcycle", "Town02")])
def test_expert_reaches_the_goal_through_noise(vehicle, town):
    env = AddNoise(gym.make("vtg_gym/Drive-v0", vehicle=vehicle, town=town, camera_enabled=False,
                            route_length_m=SHORT), period_s=5.0)
    agent = make_agent("expert")
    check_agent(agent)
    try:
        for seed in (1, 2):
            infos = drive(env, agent, seed)
            assert infos[-1]["outcome"] == "success", (vehicle, seed, infos[-1]["outcome"], infos[-1]["collision"])
            assert infos[-1]["noise_events"] >= 2
            speeds = np.array([i["speed"] for i in infos])
            assert 9.5 < speeds.max() < 12.5  # tracks about 40 km/h (11.1 m/s)
            offsets = np.abs([i["lane_offset_m"] for i in infos])
            assert offsets.max() < 1.75  # never leaves its lane (3.5 m wide)
    finally:
        env.close()


class ScriptedTraffic:
    """Test traffic: one box that the test places on the route (parked car) or walks across it."""

    instances = []

    def __init__(self, client, town, density=0.0):
        self.client = client
        self.kind = CollisionClass.VEHICLE
        self.size = (4.5, 1.8)
        self.body = None
        self.body_classes = {}
        self.pos = np.zeros(2)
        self.yaw = 0.0
        self.vel = np.zeros(2)
        ScriptedTraffic.instances.append(self)

    def set_ego_vehicle(self, spec):
        pass

    def set_camera(self, camera):
        pass

    def configure(self, kind, size, xy, yaw, vel):
        self.kind, self.size = kind, size
        if self.body is not None:
            p.removeBody(self.body, physicsClientId=self.client)
        half = [size[0] / 2, size[1] / 2, 0.9]
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=self.client)
        self.body = p.createMultiBody(0, shape, basePosition=[xy[0], xy[1], 0.9], physicsClientId=self.client)
        self.body_classes = {self.body: kind}
        self.pos, self.yaw, self.vel = np.array(xy, float), float(yaw), np.array(vel, float)
        self._place()

    def _place(self):
        q = p.getQuaternionFromEuler([0, 0, self.yaw])
        p.resetBasePositionAndOrientation(self.body, [self.pos[0], self.pos[1], 0.9], q, physicsClientId=self.client)

    def reset(self, rng, ego_xy, ego_yaw, ego_path):
        pass

    def tick(self, dt, ego_xy, ego_yaw, ego_speed):
        if self.body is not None and np.any(self.vel):
            self.pos = self.pos + self.vel * dt
            self._place()

    def obstacles(self):
        if self.body is None:
            return []
        return [Obstacle(self.kind, tuple(self.pos), self.yaw, tuple(self.vel), self.size[0], self.size[1])]

    def close(self):
        pass


register_traffic("scripted_test", ScriptedTraffic)


def straight_start(env, min_straight_m=70.0):
    """A seed whose route runs straight for its first ``min_straight_m``."""
    for seed in range(200):
        env.reset(seed=seed)
        r = env.unwrapped.route
        first = r.s <= min_straight_m
        if r.length > min_straight_m + 40 and np.ptp(r.yaw[first]) < 0.02:
            return seed
    raise AssertionError("no straight start found")


@pytest.fixture(scope="module")
def scripted_env():
    env = gym.make("vtg_gym/Drive-v0", traffic="scripted_test", camera_enabled=False, route_length_m=(130.0, 300.0))
    yield env
    env.close()


def run_scripted(env, seed, kind, size, s_m, lateral_m, vel_fn, steps):
    env.reset(seed=seed)
    route = env.unwrapped.route
    i = route.index_at(s_m)
    yaw = float(route.yaw[i])
    t, n = np.array([np.cos(yaw), np.sin(yaw)]), np.array([-np.sin(yaw), np.cos(yaw)])
    xy = route.xy[i] + lateral_m * n
    traffic = env.unwrapped.world.traffic
    traffic.configure(kind, size, xy, yaw, vel_fn(t, n))
    agent = ExpertAgent()
    agent.reset(env)
    infos, decisions = [], []
    for _ in range(steps):
        _, _, term, trunc, info = env.step(agent.act(None, None))
        infos.append(info)
        decisions.append(agent.last)
        if term or trunc:
            break
    return infos, decisions, xy


def test_expert_stops_behind_a_parked_car(scripted_env):
    seed = straight_start(scripted_env)
    infos, decisions, xy = run_scripted(scripted_env, seed, CollisionClass.VEHICLE, (4.5, 1.8), 50.0, 0.0,
                                        lambda t, n: np.zeros(2), steps=15 * 20)
    assert all(i["collision"] == "none" for i in infos)
    assert "outcome" not in infos[-1]  # still waiting, no crash
    last = infos[-1]
    gap = 50.0 - last["route_progress_m"] - 4.5 / 2 - 4.5 / 2  # car centre to parked car's rear bumper
    assert abs(last["speed"]) < 0.2 and 2.0 < gap < 8.0, (last["speed"], gap)


def test_expert_waits_for_a_crossing_pedestrian_then_goes(scripted_env):
    seed = straight_start(scripted_env)
    infos, decisions, _ = run_scripted(scripted_env, seed, CollisionClass.PEDESTRIAN, (0.5, 0.5), 45.0, 6.0,
                                       lambda t, n: -1.3 * n, steps=15 * 60)
    assert all(i["collision"] == "none" for i in infos)
    assert min(d.obstacle_limit_m_s for d in decisions) < 3.0  # it slowed down for the pedestrian
    assert infos[-1]["outcome"] == "success"


def test_obstacle_limit_geometry():
    env = gym.make("vtg_gym/Drive-v0", camera_enabled=False, route_length_m=(130.0, 300.0))
    try:
        seed = straight_start(env)
        env.reset(seed=seed)
        route = env.unwrapped.route
        cfg = ExpertConfig()
        i = route.index_at(30.0)
        yaw = float(route.yaw[i])
        t, n = np.array([np.cos(yaw), np.sin(yaw)]), np.array([-np.sin(yaw), np.cos(yaw)])

        def limit(pos, vel, kind=CollisionClass.VEHICLE, size=(4.5, 1.8), yaw_=yaw):
            ob = Obstacle(kind, tuple(pos), yaw_, tuple(vel), *size)
            return obstacle_limit(route, 0.0, 11.0, 4.5, 1.8, [ob], cfg)

        lead = limit(route.xy[i], 11.0 * t)
        assert np.isfinite(lead.speed_m_s) and lead.speed_m_s > 8.0  # far lead at our speed: follow, no stop
        close_stopped = limit(route.xy[route.index_at(10.0)], np.zeros(2))
        assert close_stopped.distance_m == pytest.approx(10.0 - 2.25 - 2.25, abs=0.3)
        assert close_stopped.speed_m_s < 3.0 and close_stopped.required_decel_m_s2 > cfg.comfort_decel_m_s2
        oncoming = limit(route.xy[i] + 3.5 * n, -11.0 * t, yaw_=yaw + np.pi)
        assert oncoming.speed_m_s == np.inf  # the other lane is not our path
        sidewalk = limit(route.xy[i] - 4.0 * n, 1.4 * t, kind=CollisionClass.PEDESTRIAN, size=(0.5, 0.5))
        assert sidewalk.speed_m_s == np.inf  # walking along the kerb: no reason to stop
        crossing = limit(route.xy[i] - 4.0 * n, 1.4 * n, kind=CollisionClass.PEDESTRIAN, size=(0.5, 0.5))
        assert crossing.speed_m_s < 11.0  # stepping onto the road ahead: slow down
        behind = limit(route.xy[0] - 10.0 * t, 11.0 * t)
        assert behind.speed_m_s == np.inf
        # a standing car poking 0.35 m into the corridor but leaving 0.4 m beside us: creep past it
        poking = limit(route.xy[i] + (0.9 + 0.4 + 0.9) * n, np.zeros(2))
        assert poking.speed_m_s == pytest.approx(cfg.creep_speed_kmh / 3.6)
        # a car standing across our lane: stop crossing_gap_m earlier than behind a car in our lane
        across = limit(route.xy[i], np.zeros(2), yaw_=yaw + np.pi / 2)
        d = across.distance_m
        assert d == pytest.approx(30.0 - 2.25 - 0.9, abs=0.3)
        want = np.sqrt(2 * cfg.comfort_decel_m_s2 * (d - cfg.stop_gap_m - cfg.crossing_gap_m))
        assert across.speed_m_s == pytest.approx(want, rel=1e-6)
    finally:
        env.close()


def test_expert_config_and_reset_errors():
    with pytest.raises(ValueError, match="valid keys"):
        ExpertAgent(lookahed_min_m=2.0)
    with pytest.raises(ValueError, match="lookahead_max_m"):
        ExpertConfig(lookahead_min_m=5.0, lookahead_max_m=4.0)
    with pytest.raises(RuntimeError, match="reset"):
        ExpertAgent().act({}, {})


def test_expert_in_dynamic_traffic():
    env = AddNoise(gym.make("vtg_gym/Drive-v0", traffic="dynamic", camera_enabled=False, route_length_m=SHORT),
                   period_s=5.0)
    agent = ExpertAgent()
    try:
        outcomes = [drive(env, agent, seed)[-1] for seed in range(4)]
        assert [o["outcome"] for o in outcomes] == ["success"] * 4, outcomes  # the README: 100% on the grid
    finally:
        env.close()


def test_junction_gate_waits_for_a_vehicle_inside_the_junction():
    from vtg_gym.expert.junctions import junction_gate, route_junctions

    env = gym.make("vtg_gym/Drive-v0", camera_enabled=False, route_length_m=(150.0, 400.0))
    try:
        for seed in range(50):
            env.reset(seed=seed)
            route = env.unwrapped.route
            spans = route_junctions(route, env.unwrapped.town.graph)
            if spans and spans[0].s_start > 40.0:
                break
        else:
            raise AssertionError("no route in 50 seeds reaches a junction more than 40 m after its start")
        span = spans[0]
        s_front = span.s_start - 20.0
        crossing = Obstacle(CollisionClass.VEHICLE, tuple(span.centre), float(route.yaw[route.index_at(span.s_start)]) + 1.4,
                            (0.0, 0.0), 4.5, 1.8)
        assert junction_gate(route, spans, s_front, [crossing], 1.8, 45.0) == pytest.approx(20.0)
        i = route.index_at((span.s_start + span.s_end) / 2)
        leader = Obstacle(CollisionClass.VEHICLE, tuple(route.xy[i]), float(route.yaw[i]), (5.0, 0.0), 4.5, 1.8)
        assert junction_gate(route, spans, s_front, [leader], 1.8, 45.0) == np.inf  # followed, not waited for
        walker = Obstacle(CollisionClass.PEDESTRIAN, tuple(span.centre), 0.0, (0.0, 0.0), 0.5, 0.5)
        assert junction_gate(route, spans, s_front, [walker], 1.8, 45.0) == np.inf
        assert junction_gate(route, spans, span.s_start + 1.0, [crossing], 1.8, 45.0) == np.inf  # committed
        far = Obstacle(CollisionClass.VEHICLE, tuple(span.centre + 3 * span.radius), 0.0, (0.0, 0.0), 4.5, 1.8)
        assert junction_gate(route, spans, s_front, [far], 1.8, 45.0) == np.inf
    finally:
        env.close()


def test_expert_counter_steers_the_strongest_perturbation_within_the_kerbs_and_smoothly():
    """Half of full lock for 1 s at 40 km/h on a straight road: the motorcycle's yaw-rate damping
    counter-steers it before it reaches the lamps 0.6 m behind the kerb (2.35 m from the lane centre;
    it used to stray 2.1 m), and it steers smoothly (no ringing at the control rate)."""
    env = gym.make("vtg_gym/Drive-v0", vehicle="motorcycle", camera_enabled=False, route_length_m=(300.0, 500.0))
    try:
        for seed in range(300):
            env.reset(seed=seed)
            r = env.unwrapped.route
            if np.ptp(r.yaw[r.s < 150.0]) < 0.02:
                break
        else:
            raise AssertionError("no route in 300 seeds runs straight for its first 150 m")
        agent = ExpertAgent()
        agent.reset(env)
        t0, dur, steer, offsets = 8.0, 1.0, [], []
        for i in range(15 * 14):
            a = agent.act(None, None)
            steer.append(float(a[0]))
            t = i / 15.0
            if t0 <= t < t0 + dur:
                a = a.copy()
                a[0] = np.clip(a[0] - 0.5 * (1.0 - abs(2.0 * (t - t0) / dur - 1.0)), -1.0, 1.0)
            _, _, term, trunc, info = env.step(a)
            assert not term, info["outcome"]
            offsets.append(abs(info["lane_offset_m"]))
        lamp_edge = 1.75 + 0.6 - 0.125  # kerb, lamp line, lamp half size [m]
        assert max(offsets) < lamp_edge - 0.52 - 0.1  # its wheels (0.52 m out) stay 0.1 m clear
        assert np.abs(np.diff(steer[: int(t0 * 15)])).sum() / t0 < 0.1  # [full lock per second]
    finally:
        env.close()
