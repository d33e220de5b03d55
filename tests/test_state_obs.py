"""``observation="state"``: the documented kinematic vector, on scripted drives."""

import gymnasium as gym
import numpy as np
import pytest

import vtg_gym  # noqa: F401
from test_expert import ScriptedTraffic, straight_start  # noqa: F401  (registers scripted_test traffic)
from vtg_gym.envs.state_obs import CORRIDOR_RANGE_M, CROSSING_HORIZON_S, STATE_FEATURES, STATE_SIZE
from vtg_gym.collision import CollisionClass

F = {f.name: i for i, f in enumerate(STATE_FEATURES)}


@pytest.fixture(scope="module")
def env():
    e = gym.make("vtg_gym/Drive-v0", observation="state", traffic="scripted_test", route_length_m=(130.0, 300.0))
    yield e
    e.close()


def _place(env, kind, size, s_m, lateral_m, speed=0.0):
    route = env.unwrapped.route
    i = route.index_at(s_m)
    yaw = float(route.yaw[i])
    n = np.array([-np.sin(yaw), np.cos(yaw)])
    t = np.array([np.cos(yaw), np.sin(yaw)])
    env.unwrapped.world.traffic.configure(kind, size, route.xy[i] + lateral_m * n, yaw, speed * t)


def test_size_and_space(env):
    assert STATE_SIZE == 22 == env.observation_space.shape[0]
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    assert obs[F["command_left"]] + obs[F["command_right"]] + obs[F["command_straight"]] == 1.0


def test_gap_and_closing_speed_to_a_placed_vehicle(env):
    seed = straight_start(env.unwrapped)
    env.reset(seed=seed)
    spec = env.unwrapped.vehicle_spec
    _place(env, CollisionClass.VEHICLE, (4.5, 1.8), 40.0, 0.0)
    obs = env.step(np.zeros(3, np.float32))[0]
    s_ego = env.unwrapped._s
    expected = 40.0 - 2.25 - spec.length_m / 2 - s_ego
    assert obs[F["vehicle_gap"]] * CORRIDOR_RANGE_M == pytest.approx(expected, abs=0.6)
    assert obs[F["pedestrian_gap"]] == 1.0 and obs[F["pedestrian_closing_speed"]] == 0.0
    for _ in range(30):  # drive towards it: the gap shrinks, the closing speed is the ego's speed
        obs, _, _, _, info = env.step(np.array([0.0, 0.6, 0.0], np.float32))
    assert obs[F["vehicle_gap"]] * CORRIDOR_RANGE_M < expected - 2.0
    assert obs[F["vehicle_closing_speed"]] * 10.0 == pytest.approx(info["speed"], abs=0.3)
    # the same car one lane over (3.5 m left) is not in the corridor
    _place(env, CollisionClass.VEHICLE, (4.5, 1.8), 40.0, 3.5)
    obs = env.step(np.zeros(3, np.float32))[0]
    assert obs[F["vehicle_gap"]] == 1.0 and obs[F["vehicle_closing_speed"]] == 0.0


def test_pedestrian_walking_towards_the_ego_closes_faster(env):
    seed = straight_start(env.unwrapped)
    env.reset(seed=seed)
    _place(env, CollisionClass.PEDESTRIAN, (0.5, 0.5), 30.0, 0.0, speed=-1.5)
    obs = env.step(np.zeros(3, np.float32))[0]
    assert obs[F["pedestrian_closing_speed"]] * 10.0 == pytest.approx(1.5, abs=0.1)
    assert obs[F["vehicle_gap"]] == 1.0


def test_a_pedestrian_walking_towards_the_lane_is_seen_before_it_is_in_the_corridor(env):
    seed = straight_start(env.unwrapped)
    env.reset(seed=seed)
    spec = env.unwrapped.vehicle_spec
    # 30 m ahead, 4 m to the left, walking right at 1.5 m/s: it enters the corridor after about
    # (4 - ego half width - its half width) / 1.5 = 1.9 s
    route, i = env.unwrapped.route, env.unwrapped.route.index_at(30.0)
    yaw = float(route.yaw[i])
    towards = -1.5 * np.array([-np.sin(yaw), np.cos(yaw)])
    beside = route.xy[i] + 4.0 * np.array([-np.sin(yaw), np.cos(yaw)])
    env.unwrapped.world.traffic.configure(CollisionClass.PEDESTRIAN, (0.5, 0.5), beside, yaw - np.pi / 2, towards)
    obs = env.step(np.zeros(3, np.float32))[0]
    assert obs[F["pedestrian_gap"]] == 1.0  # not in the corridor yet
    t_in = obs[F["pedestrian_crossing_time"]] * CROSSING_HORIZON_S
    assert t_in == pytest.approx((4.0 - 0.25 - spec.width_m / 2) / 1.5, abs=0.3)
    expected_gap = 30.0 - 0.25 - spec.length_m / 2 - env.unwrapped._s
    assert obs[F["pedestrian_crossing_gap"]] * CORRIDOR_RANGE_M == pytest.approx(expected_gap, abs=0.8)
    assert obs[F["vehicle_crossing_gap"]] == 1.0 and obs[F["vehicle_crossing_time"]] == 1.0
    for _ in range(8):  # about half a second later it is that much nearer its entry
        obs = env.step(np.zeros(3, np.float32))[0]
    assert obs[F["pedestrian_crossing_time"]] * CROSSING_HORIZON_S < t_in - 0.3
    # walking away from the road: it never crosses
    env.unwrapped.world.traffic.configure(CollisionClass.PEDESTRIAN, (0.5, 0.5), beside, yaw + np.pi / 2, -towards)
    obs = env.step(np.zeros(3, np.float32))[0]
    assert obs[F["pedestrian_crossing_gap"]] == 1.0 and obs[F["pedestrian_crossing_time"]] == 1.0


def test_lane_offset_and_route_geometry_signs(env):
    seed = straight_start(env.unwrapped)
    env.reset(seed=seed)
    _place(env, CollisionClass.VEHICLE, (0.5, 0.5), 120.0, 6.0)  # out of the way
    for _ in range(40):  # a gentle left swerve: left of the centre line, route to the ego's right
        obs, _, _, _, info = env.step(np.array([0.15, 0.5, 0.0], np.float32))
    assert info["lane_offset_m"] > 0.3
    assert obs[F["lane_offset"]] == pytest.approx(info["lane_offset_m"] / 2.0, abs=1e-5)
    assert obs[F["heading_error"]] == pytest.approx(info["heading_error_rad"] / np.pi, abs=1e-5)
    assert obs[F["heading_error"]] > 0 and obs[F["route_heading_5m"]] < 0 and obs[F["route_y_10m"]] < 0
    assert obs[F["speed"]] * 40 / 3.6 == pytest.approx(info["speed"], abs=1e-4)


def test_camera_plus_state_holds_the_same_vector():
    a = gym.make("vtg_gym/Drive-v0", observation="state")
    b = gym.make("vtg_gym/Drive-v0", observation="camera+state", camera={"height": 16, "width": 24})
    try:
        oa, _ = a.reset(seed=2)
        ob, _ = b.reset(seed=2)
        assert set(ob) == {"image", "speed", "command", "odometry", "state"} and b.observation_space.contains(ob)
        np.testing.assert_array_equal(oa, ob["state"])
        act = np.array([0.1, 0.5, 0.0], np.float32)
        np.testing.assert_array_equal(a.step(act)[0], b.step(act)[0]["state"])
    finally:
        a.close()
        b.close()
    with pytest.raises(ValueError, match=r"unknown observation 'lidar'; valid choices are \['camera', 'state'"):
        gym.make("vtg_gym/Drive-v0", observation="lidar")


def test_the_readme_table_is_the_feature_table():
    from pathlib import Path

    from vtg_gym.envs.state_obs import feature_table

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    assert feature_table() in readme and f"({STATE_SIZE},), float32)" in readme


def test_a_footprint_is_tracked_against_the_route_window():
    """The geometry the expert's obstacle limit and the crossing features share: a 4 x 2 m car 3 m
    left of a straight route, crossing it at right angles, then another ahead along it."""
    from vtg_gym.traffic.corridor import track_against_route

    pts = np.stack([np.arange(0.0, 20.0), np.zeros(20)], 1)
    yaw = np.zeros(20)
    tangent = np.stack([np.cos(yaw), np.sin(yaw)], 1)
    centres = np.array([[5.2, 3.0], [5.2, -1.0], [12.0, 0.5]])
    yaws = np.array([-np.pi / 2, -np.pi / 2, 0.0])
    t = track_against_route(pts, yaw, tangent, centres, yaws, 4.0, 2.0)
    np.testing.assert_array_equal(t.near, [5, 5, 12])
    np.testing.assert_allclose(t.lateral, [3.0, 1.0, 0.5])
    np.testing.assert_allclose(t.along, [0.2, 0.2, 0.0], atol=1e-12)
    np.testing.assert_allclose(t.half_across, [2.0, 2.0, 1.0], atol=1e-12)  # crossing: its length lies across
    np.testing.assert_allclose(t.half_along, [1.0, 1.0, 2.0], atol=1e-12)
