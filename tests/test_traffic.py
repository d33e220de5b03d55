"""Dynamic traffic: registry and density, determinism, spawn rules, junction conflicts, contacts with
the ego classed by kind, no rear-ending of a stopped ego, mid-block crossings in front of the ego
beyond its stopping distance, and agents drawn in the camera only when in view."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import vtg_gym  # noqa: F401
from vtg_gym.envs.config import DriveConfig
from vtg_gym.town import load_town
from vtg_gym.traffic import obb
from vtg_gym.traffic.kinds import TRAFFIC_KINDS, register_traffic
from vtg_gym.traffic.config import DynamicTrafficConfig
from vtg_gym.traffic.dynamic import DynamicTraffic, in_wedge, road_km
from vtg_gym.traffic.junctions import connector_geometry, waiting_overlaps
from vtg_gym.traffic.pedestrians import Mode
from vtg_gym.tools.traffic_video import demo_action
from vtg_gym.collision import CollisionClass

BRAKE = np.array([0.0, 0.0, 1.0], np.float32)
FULL_THROTTLE = np.array([0.0, 1.0, 0.0], np.float32)


@pytest.fixture(scope="module")
def env():
    e = gym.make("vtg_gym/Drive-v0", town="Town01", traffic="dynamic", traffic_density=0.5)
    yield e
    e.close()


def ego_lane(env):
    """(lane, s) of the ego at the start of its route, and the traffic object."""
    base = env.unwrapped
    traffic = base.world.traffic
    st = base.world.ego_state()
    where = traffic.net.locate(st.position[:2], st.yaw)
    assert where is not None
    return where, traffic


def reset_with_room(env, ahead: float, behind: float, seed0: int = 0):
    """Reset with the first seed whose start leaves ``behind`` and ``ahead`` metres on the ego's lane;
    clears that lane of other vehicles."""
    for seed in range(seed0, seed0 + 60):
        env.reset(seed=seed)
        (lane, s), traffic = ego_lane(env)
        if s - behind > 5.0 and s + ahead < traffic.net.length[lane] - 5.0:
            f = traffic.fleet
            f.active &= f.plan[:, 0] != lane
            return lane, s, traffic
    raise AssertionError("no seed with room on the ego's lane")


def test_a_taken_traffic_name_is_refused_unless_overwritten():
    with pytest.raises(ValueError, match="'dynamic' is already registered"):
        register_traffic("dynamic", object)
    register_traffic("dynamic", DynamicTraffic)  # the same class again is no change
    assert TRAFFIC_KINDS["dynamic"] is DynamicTraffic
    with pytest.raises(ValueError, match="non-empty string"):
        register_traffic("", DynamicTraffic)
    with pytest.raises(ValueError, match="unknown traffic 'busy'; valid choices are"):
        DriveConfig(traffic="busy")


def test_dynamic_traffic_is_registered_and_density_sets_the_numbers():
    assert TRAFFIC_KINDS["dynamic"] is DynamicTraffic
    assert DriveConfig(traffic="dynamic", traffic_density=0.3).traffic == "dynamic"
    cfg = DynamicTrafficConfig()
    km = road_km(load_town("Town01"))
    assert km == pytest.approx(1.79, abs=0.005)  # the summed length of Town01's roads (each road once)
    # round(density * 25 vehicles/km * 1.79 km), round(density * 40 pedestrians/km * 1.79 km):
    # 44.75 -> 45 and 71.6 -> 72 at density 1; 22.4 -> 22 and 35.8 -> 36 at 0.5
    assert (cfg.vehicles_per_km, cfg.pedestrians_per_km) == (25.0, 40.0)
    assert cfg.counts(1.0, km) == (45, 72) and cfg.counts(0.5, km) == (22, 36) and cfg.counts(0.0, km) == (0, 0)
    with pytest.raises(ValueError, match="0..1"):
        cfg.counts(1.5, km)


def test_zero_density_has_no_agents():
    e = gym.make("vtg_gym/Drive-v0", town="Town02", traffic="dynamic", traffic_density=0.0, camera_enabled=False)
    try:
        e.reset(seed=0)
        for _ in range(5):
            e.step(FULL_THROTTLE)
        assert e.unwrapped.world.traffic.obstacles() == [] and e.unwrapped.world.traffic.body_classes == {}
    finally:
        e.close()


def test_junction_conflicts_come_from_geometry():
    for name in ("Town01", "Town02"):
        town = load_town(name)
        assert waiting_overlaps(town) == []  # a vehicle at a stop line is in no connector's way
    town = load_town("Town01")
    g, geo = town.graph, connector_geometry(town)
    conns = [lane for lane in g.lanes if lane.kind == "junction" and lane.where[0] == "n11"]  # a 4-way junction
    assert len(conns) == 12

    def arms(lane):
        return g.lanes[g.predecessors(lane.id)[0]].where[0], g.lanes[g.successors(lane.id)[0]].where[1]

    straight = [c for c in conns if c.turn.value == "straight"]
    for a in straight:
        for b in straight:
            if a.id == b.id:
                continue
            opposite = arms(a) == arms(b)[::-1]
            assert geo.conflicts(a.id, b.id) != opposite  # opposing straights pass, crossing ones conflict
    # Two connectors onto one exit lane (a merge) always conflict.
    for a in conns:
        for b in conns:
            if a.id != b.id and arms(a)[1] == arms(b)[1]:
                assert geo.conflicts(a.id, b.id)


def test_same_seed_and_actions_give_bit_identical_observations():
    kw = dict(town="Town02", traffic="dynamic", traffic_density=1.0)
    e1, e2 = gym.make("vtg_gym/Drive-v0", **kw), gym.make("vtg_gym/Drive-v0", **kw)
    try:
        obs, _ = e1.reset(seed=21)
        frames, actions, obstacles = [obs["image"]], [], []
        for _ in range(120):
            a = demo_action(e1.unwrapped.privileged())
            obs, _, term, trunc, _ = e1.step(a)
            actions.append(a)
            frames.append(obs["image"])
            obstacles.append(e1.unwrapped.world.traffic.obstacles())
            if term or trunc:
                break
        assert len(actions) > 60
        assert any(o.kind == CollisionClass.VEHICLE for o in obstacles[-1])
        for env in (e2, e1):  # another env, and the same env again after an episode in between
            if env is e1:
                env.reset(seed=3)
                env.step(FULL_THROTTLE)
            obs, _ = env.reset(seed=21)
            assert np.array_equal(obs["image"], frames[0])
            for k, a in enumerate(actions):
                obs, *_ = env.step(a)
                assert np.array_equal(obs["image"], frames[k + 1]), f"step {k}"
                assert env.unwrapped.world.traffic.obstacles() == obstacles[k]
    finally:
        e1.close()
        e2.close()


def test_spawns_keep_clear_of_the_ego_its_path_and_each_other(env):
    base = env.unwrapped
    spawn = DynamicTrafficConfig().spawn
    for seed in range(8):
        env.reset(seed=seed)
        traffic = base.world.traffic
        f, w = traffic.fleet, traffic.crowd
        ego = base.world.ego_state().position[:2]
        route = base.route
        path = route.xy[: route.index_at(2.0 * base.config.target_speed_m_s + 5.0) + 1]
        fp = f.footprints()
        assert len(fp) == traffic.n_vehicles  # everyone found a place
        assert np.linalg.norm(fp.centre - ego, axis=1).min() >= spawn.ego_clearance_m
        assert np.linalg.norm(w.xy[w.active] - ego, axis=1).min() >= spawn.ego_clearance_m
        assert fp.distance_to(path).min() >= spawn.path_clearance_m
        i, j = np.triu_indices(len(fp), 1)
        assert not obb.overlap(fp.centre[i], fp.yaw[i], fp.half_l[i], fp.half_w[i],
                               fp.centre[j], fp.yaw[j], fp.half_l[j], fp.half_w[j]).any()
        p = w.xy[w.active]
        d = np.linalg.norm(p[:, None] - p[None], axis=2) + np.eye(len(p)) * 1e3
        assert d.min() >= 1.5
        assert (w.mode[w.active] == Mode.WALK).all()


def test_a_stopped_ego_is_not_hit_from_behind(env):
    lane, s, traffic = reset_with_room(env, ahead=5.0, behind=45.0)
    f = traffic.fleet
    f.place(0, lane, s - 40.0, speed=10.0, desired_speed=11.0)
    for _ in range(150):
        _, _, term, _, info = env.step(BRAKE)
        assert not term and info["collision"] == "none"
    assert f.plan[0, 0] == lane and f.v[0] < 0.05  # it waits behind the ego ...
    gap = (s - traffic.ego_length_m / 2) - (f.s[0] + f.length[0] / 2)
    assert 0.5 < gap < 6.0  # ... at a short, positive bumper gap


@pytest.mark.parametrize("kind", ["vehicle", "pedestrian"])
def test_contacts_with_traffic_end_the_episode_with_their_class(env, kind):
    lane, s, traffic = reset_with_room(env, ahead=20.0, behind=0.0, seed0=30)
    net = traffic.net
    if kind == "vehicle":
        traffic.fleet.place(1, lane, s + 14.0, speed=0.0, desired_speed=0.0)
    else:  # somebody standing in the ego's lane, 14 m ahead
        crowd = traffic.crowd
        road, t = int(net.lane_road[lane]), net.road_t(lane, s + 14.0)
        side = 1 if net.lane_forward[lane] else -1  # the ego's lane is on the right of its direction
        trip = crowd.start_crossing(0, road, t, side)
        crowd.mode[0] = Mode.CROSS
        trip.segment, trip.along = 1, crowd.cfg.kerb_wait_offset_m + net.lane_width / 2
        crowd.speed[0] = 0.0
    for _ in range(120):
        _, _, term, _, info = env.step(FULL_THROTTLE)
        if term:
            break
    assert term and info["outcome"] == "collision" and info["collision"] == kind


def test_midblock_crossings_start_beyond_the_egos_stopping_distance(env):
    base = env.unwrapped
    crowd = base.world.traffic.crowd
    safety = crowd.safety
    crowd.cfg = dataclasses.replace(crowd.cfg, ego_crossings_per_min=600.0)  # always looking
    try:
        checked, stopped_for = 0, 0
        for seed in range(44, 52):
            env.reset(seed=seed)
            state: dict[int, bool] = {}
            for _ in range(300):
                priv = base.privileged()
                _, _, term, trunc, info = env.step(demo_action(priv))
                assert info["collision"] == "none"  # a careful driver can always stop for them
                ego = base.world.ego_state()
                for i, trip in crowd.trips.items():
                    if not trip.targeted or crowd.mode[i] != Mode.CROSS or state.get(i):
                        continue
                    state[i] = True
                    heading = np.array([np.cos(ego.yaw), np.sin(ego.yaw)])
                    line = 0.5 * (trip.crossing.points[1] + trip.crossing.points[2])
                    ahead = float((line - ego.position[:2]) @ heading) - traffic_ego_half(base)
                    if ahead < -traffic_ego_half(base):
                        continue  # it waited for traffic until the ego had passed: it crosses behind it
                    # (The pedestrian decided a step earlier, before the ego's last step.)
                    assert ahead >= safety.ego_stopping_distance(ego.speed) - ego.speed * base.config.dt - 0.5
                    checked += 1
                if any(t.targeted and crowd.mode[i] == Mode.CROSS for i, t in crowd.trips.items()) and ego.speed < 0.5:
                    stopped_for += 1
                if term or trunc:
                    break
            if checked >= 2 and stopped_for:
                break
        assert checked >= 2 and stopped_for > 0
    finally:
        crowd.cfg = DynamicTrafficConfig().pedestrian


def traffic_ego_half(base) -> float:
    return base.world.traffic.ego_length_m / 2


def test_agents_are_drawn_in_view_and_hidden_outside_it(env):
    lane, s, traffic = reset_with_room(env, ahead=20.0, behind=0.0, seed0=10)
    f = traffic.fleet
    base = env.unwrapped
    far_lane = int(np.argmax(traffic.net.length * ~traffic.net.is_connector))
    f.place(2, lane, s + 15.0, speed=0.0, desired_speed=0.0)
    obs_with, *_ = env.step(BRAKE)
    assert traffic.bodies.visible[2]
    ego = base.world.ego_state()
    st = traffic.cfg
    heading = np.array([np.cos(ego.yaw), np.sin(ego.yaw)])
    xy = np.concatenate([f.xy, traffic.crowd.xy])
    active = np.concatenate([f.active, traffic.crowd.active])
    in_view = in_wedge(xy, traffic._radius, ego.position[:2] - heading * st.view_back_m, ego.yaw,
                       traffic.view_half_angle_rad, st.view_far_m + st.view_back_m)
    assert np.array_equal(traffic.bodies.visible, in_view & active)
    assert (active & ~in_view).any() and (active & in_view).any()
    # The same view without the vehicle in front: the camera saw it.
    f.place(2, far_lane, 10.0, speed=0.0, desired_speed=0.0)
    obs_without, *_ = env.step(BRAKE)
    centre = (slice(30, 60), slice(80, 120))
    diff = np.abs(obs_with["image"][centre].astype(int) - obs_without["image"][centre].astype(int)).sum(-1)
    assert (diff > 30).mean() > 0.05


@pytest.mark.parametrize("fov_deg", [90.0, 150.0])
def test_the_view_wedge_follows_the_cameras_field_of_view(fov_deg):
    """A road user 40 m away, 70 degrees off the ego's heading, is inside a 150-degree camera's image: it must be
    drawn, not hidden; outside a 90-degree camera's it is hidden as before (the default is unchanged)."""
    e = gym.make("vtg_gym/Drive-v0", town="Town01", traffic="dynamic", traffic_density=0.2,
                 camera={"fov_deg": fov_deg, "height": 24, "width": 48})
    try:
        e.reset(seed=0)
        traffic = e.unwrapped.world.traffic
        assert traffic.view_half_angle_rad == pytest.approx(
            max(DynamicTrafficConfig().view_half_angle_rad, np.radians(fov_deg) / 2 + traffic.cfg.view_margin_rad))
        ego = e.unwrapped.world.ego_state()
        ang = ego.yaw + np.radians(70.0)
        xy = ego.position[:2] + 40.0 * np.array([[np.cos(ang), np.sin(ang)]])  # 58 degrees from the wedge apex
        shown = traffic._in_view(xy, np.array([1.0]), ego.position[:2], ego.yaw)
        assert bool(shown[0]) == (fov_deg == 150.0)
    finally:
        e.close()


def test_out_of_view_spawning_leaves_the_first_frame_to_fill_up():
    import pybullet as p

    base_cfg = DynamicTrafficConfig()
    cfg = dataclasses.replace(base_cfg, spawn=dataclasses.replace(base_cfg.spawn, out_of_view=True))
    town = load_town("Town02")
    client = p.connect(p.DIRECT)
    try:
        traffic = DynamicTraffic(client, town, 0.5, cfg)
        lane = town.graph.road_lanes[0]
        xy, yaw = lane.points[30], float(lane.yaw[30])
        traffic.reset(np.random.default_rng(0), xy, yaw, lane.points[30:80])
        assert traffic.fleet.active.sum() == traffic.n_vehicles and traffic.crowd.active.sum() == traffic.n_pedestrians
        assert not traffic.bodies.visible.any()  # nobody in view at the start ...
        for _ in range(300):
            traffic.tick(1.0 / 15.0, xy, yaw, 0.0)
        assert traffic.bodies.visible.any()  # ... until they come into it
    finally:
        p.disconnect(client)


def _connector(graph, start, end):
    """The connector lane that runs from ``start`` to ``end`` (points in the world)."""
    for lane in graph.lanes:
        if (lane.kind == "junction" and np.hypot(*(lane.points[0] - start)) < 1.0
                and np.hypot(*(lane.points[-1] - end)) < 1.0):
            return lane.id
    raise AssertionError(f"no connector from {start} to {end}")


@pytest.fixture()
def bare_traffic():
    """Town01 dynamic traffic in a client of its own, emptied: the test places whom it needs."""
    import pybullet as p

    client = p.connect(p.DIRECT)
    town = load_town("Town01")
    traffic = DynamicTraffic(client, town, 0.5)
    lane = town.graph.road_lanes[0]
    traffic.reset(np.random.default_rng(0), lane.points[30], float(lane.yaw[30]), lane.points[30:80])
    traffic.fleet.active[:] = False
    traffic.crowd.active[:] = False
    yield traffic
    p.disconnect(client)


def test_a_vehicle_turning_past_a_small_ego_keeps_its_gap_to_the_egos_real_footprint(bare_traffic):
    """The motorcycle stands half-way round its left turn at Town01's (110, 200) T-junction; a vehicle
    turns left from the east arm into the south arm past its nose. A 5 m x 2 m box round the
    motorcycle would be in that vehicle's path and it would wait for the motorcycle, which waits for
    it; the motorcycle's own footprint (body and wheels, 2.2 m x 1.04 m) is clear, and it drives on.
    A car standing there is in its way."""
    from vtg_gym.vehicles.spec import CAR, MOTORCYCLE

    traffic = bare_traffic
    f, net = traffic.fleet, traffic.net
    conn = _connector(traffic.town.graph, np.array([120.0, 201.75]), np.array([108.25, 190.0]))
    ego_xy, ego_yaw = np.array([111.4, 192.0]), 1.71
    passed = {}
    for spec in (MOTORCYCLE, CAR):
        traffic.set_ego_vehicle(spec)
        f.place(0, conn, 2.0, speed=4.0, desired_speed=8.0)
        for _ in range(60):
            traffic.tick(1.0 / 15.0, ego_xy, ego_yaw, 0.0)
        passed[spec.name] = f.plan[0, 0] != conn or f.s[0] > net.length[conn] - 2.0
    assert traffic.ego_length_m == pytest.approx(4.5) and traffic.ego_width_m == pytest.approx(1.8)
    assert passed == {"motorcycle": True, "car": False}


def test_no_grant_across_an_ego_that_is_in_the_junction_or_about_to_enter_it(bare_traffic):
    """The ego counts as holding the connectors it is on or will enter within 3 s: a vehicle asking
    for a connector across it waits at its stop line (and its way ahead ends there), a vehicle
    whose connector does not conflict drives through, and once the ego is gone the waiting one
    gets its grant (and its way ahead runs on through the junction)."""
    from vtg_gym.vehicles.spec import CAR

    traffic = bare_traffic
    traffic.set_ego_vehicle(CAR)
    f, net, geo, g = traffic.fleet, traffic.net, traffic.fleet.geo, traffic.town.graph
    ego_conn = _connector(g, np.array([111.75, 190.0]), np.array([100.0, 201.75]))  # south -> west, left
    crossing = _connector(g, np.array([120.0, 201.75]), np.array([108.25, 190.0]))  # east -> south, left
    assert geo.conflicts(ego_conn, crossing)
    east_in = g.predecessors(crossing)[0]
    cases = {"inside": (geo.path[ego_conn][len(geo.path[ego_conn]) // 3], 0.0),
             "arriving": (np.array([111.75, 186.0]), 0.0)}  # standing, its front 1.75 m before the line
    for name, (ego_xy, speed) in cases.items():
        k = int(np.argmin(np.hypot(*(geo.path[ego_conn] - ego_xy).T)))
        ego_yaw = float(geo.path_yaw[ego_conn][k]) if name == "inside" else np.pi / 2
        f.active[:] = False
        f.junctions.reset()
        f.place(0, east_in, net.length[east_in] - 12.0, speed=5.0, desired_speed=8.0)
        f.plan[0, 1] = crossing
        for _ in range(60):
            traffic.tick(1.0 / 15.0, ego_xy, ego_yaw, speed)
        assert f.junctions.held[0] != crossing, name
        assert f.plan[0, 0] == east_in and f.v[0] < 0.1, name  # waiting at its stop line
        way = traffic.obstacles()[0].path
        to_line = np.hypot(*(np.asarray(way[-1]) - g.lanes[east_in].points[-1]))
        assert to_line < f.length[0] / 2 + f.cfg.stop_line_margin_m + 0.5, name  # it ends at the stop line
    parked = np.array([-40.0, -40.0])
    for _ in range(30):
        traffic.tick(1.0 / 15.0, parked, 0.0, 0.0)
    assert f.junctions.held[0] == crossing
    way = np.asarray(traffic.obstacles()[0].path)
    assert len(way) > 20 and np.hypot(*(way[-1] - g.lanes[east_in].points[-1])) > 10.0
