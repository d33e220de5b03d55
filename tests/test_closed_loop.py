"""Closed-loop agents: the trajectory tracker drives a plan, and learned agents run in the benchmark."""

import json
import math

import gymnasium as gym
import numpy as np
import pytest
import torch

import vtg_gym  # noqa: F401
from agents.closed_loop import TrajectoryTracker
from agents.closed_loop.tracker import gains_for
from agents.registry import get as get_model
from agents.train.checkpoint import save_checkpoint
from agents.trajectory.spec import POINT_DT_S
from agents_helpers import scratch_dir, tiny_config
from vtg_gym.agent import EpisodeDescription, make_agent
from vtg_gym.sensors.camera import CameraConfig
from vtg_gym.vehicles.spec import VEHICLES


def route_plan(base, v=9.0):
    """The plan a perfect planner would give: the route ahead at speed v, in the body frame."""
    pv = base.privileged()
    r, ego = pv.route, pv.ego
    s = pv.route_progress_m + v * POINT_DT_S * np.arange(1, 23)
    xy = np.stack([np.interp(s, r.s, r.xy[:, 0]), np.interp(s, r.s, r.xy[:, 1])], 1) - ego.position[:2]
    c, sn = np.cos(ego.yaw), np.sin(ego.yaw)
    return np.stack([-(xy @ [-sn, c]), xy @ [c, sn], np.full(22, v)], 1)


@pytest.mark.parametrize("vehicle", sorted(VEHICLES))
def test_tracker_drives_a_route_plan_to_the_goal(vehicle):
    env = gym.make("vtg_gym/Drive-v0", vehicle=vehicle, camera_enabled=False, route_length_m=(150, 250))
    try:
        _, info = env.reset(seed=1)
        base = env.unwrapped
        tracker = TrajectoryTracker(base.vehicle_spec)
        turns = 0
        while True:
            _, _, term, trunc, info = env.step(tracker.act(route_plan(base), info["speed"]))
            turns += info["command_name"] != "straight"
            if term or trunc:
                break
        assert info["outcome"] == "success" and turns > 0
    finally:
        env.close()


def test_tracker_steers_towards_the_plan_and_brakes_for_a_stop():
    tracker = TrajectoryTracker(VEHICLES["car"])
    t = np.arange(1, 23)[:, None] * POINT_DT_S
    straight = np.hstack([np.zeros((22, 1)), 8.0 * t, np.full((22, 1), 8.0)])
    left = straight.copy()
    left[:, 0] = -0.05 * left[:, 1] ** 2  # x is to the right: negative x curves left
    assert tracker.act(straight, 8.0)[0] == pytest.approx(0.0, abs=1e-6)
    assert tracker.act(left, 8.0)[0] > 0.05
    assert tracker.act(left * [-1, 1, 1], 8.0)[0] < -0.05
    stop = np.hstack([np.zeros((22, 2)), np.zeros((22, 1))])
    steer, throttle, brake = tracker.act(stop, 0.1)
    assert throttle == 0.0 and brake == 1.0
    slower = straight * [1, 1, 0.25]
    assert tracker.act(slower, 8.0)[2] > 0.0


def slowing_plan(v0=10.0, v_end=4.0):
    """A straight plan that slows evenly from v0 to v_end over its 3 s (never below stop speed)."""
    t = np.arange(1, 23) * POINT_DT_S
    v = v0 + (v_end - v0) * t / t[-1]
    s = np.cumsum(v * POINT_DT_S)
    return np.stack([np.zeros(22), s, v], 1)


def test_profile_braking_reaches_each_planned_speed_where_the_plan_says():
    """(v^2 - v_i^2) / (2 s_i), largest over the slower points; off by default, on above its threshold."""
    plan = slowing_plan()
    tracker = TrajectoryTracker(VEHICLES["car"])
    s = np.cumsum(np.linalg.norm(np.diff(np.vstack([[0, 0], plan[:, :2]]), axis=0), axis=1))
    expected = max((10.0 ** 2 - v ** 2) / (2 * d) for v, d in zip(plan[:, 2], s) if v < 10.0)
    assert tracker.profile_decel(plan, 10.0) == pytest.approx(expected)
    assert tracker.profile_decel(plan, 3.0) == 0.0  # every point faster: nothing to brake for
    default = tracker.act(plan, 10.0)
    on = TrajectoryTracker(VEHICLES["car"], gains_for(VEHICLES["car"], {"profile_decel_min_m_s2": 0.5}))
    braked = on.act(plan, 10.0)
    assert braked[2] > default[2] and braked[1] == 0.0
    above = TrajectoryTracker(VEHICLES["car"], gains_for(VEHICLES["car"], {"profile_decel_min_m_s2": expected + 0.1}))
    assert above.act(plan, 10.0)[2] == pytest.approx(default[2])  # below the threshold: the PI alone


def test_slowdown_braking_follows_the_rate_a_late_slowing_plan_asks_for():
    """A plan that slows from 10 to 5 m/s with its slowdown late (quadratic in time): followed 0.4 s ahead
    it still gets throttle. With slowdown_decel_min_m_s2 the tracker brakes at the plan's mean rate to its
    points at least slowdown_from_s ahead; a plan a little below the current speed everywhere (the
    learned plan's start) is no slowdown; below the pull-away speed it is off; bad values are refused."""
    t = np.arange(1, 23) * POINT_DT_S
    v = 10.0 - 5.0 * (t / t[-1]) ** 2
    plan = np.stack([np.zeros(22), np.cumsum(v * POINT_DT_S), v], 1)
    car = VEHICLES["car"]
    on = TrajectoryTracker(car, gains_for(car, {"slowdown_decel_min_m_s2": 1.0}))
    rate = on.slowdown_decel(plan, 10.0)
    assert rate == pytest.approx(max((10.0 - vi) / ti for vi, ti in zip(v, t) if ti >= 1.0 - 1e-9))
    default = TrajectoryTracker(car).act(plan, 10.0)
    assert default[1] > 0.0 and default[2] == 0.0  # the late slowdown is not followed
    braked = on.act(plan, 10.0)
    assert braked[1] == 0.0 and braked[2] == pytest.approx((rate - car.coast_decel_m_s2) / car.max_brake_m_s2)
    near = plan.copy()
    near[:, 2] = 9.7  # 0.3 m/s below the speed throughout: 0.3 m/s^2 at most, under the threshold
    assert on.slowdown_decel(near, 10.0) == pytest.approx(0.3 / 1.0667, rel=1e-3)
    fresh = TrajectoryTracker(car, gains_for(car, {"slowdown_decel_min_m_s2": 1.0}))
    assert fresh.act(near, 10.0) == pytest.approx(TrajectoryTracker(car).act(near, 10.0))
    slow = plan * [1, 0.15, 0.15]  # 1.5 m/s slowing to 0.75: pulling away, not braking for the plan
    assert TrajectoryTracker(car, gains_for(car, {"slowdown_decel_min_m_s2": 0.1})).act(slow, 1.5) == pytest.approx(
        TrajectoryTracker(car).act(slow, 1.5))
    for bad, message in (({"slowdown_decel_min_m_s2": -1.0}, "slowdown_decel_min_m_s2 must be >= 0"),
                         ({"slowdown_from_s": 4.0}, "slowdown_from_s must be in \\(0, 2.93\\] s")):
        with pytest.raises(ValueError, match=message):
            gains_for(car, bad)


def test_urgent_slowdown_targets_the_plans_slowest_point_at_once():
    """A plan that slows from 10 to 7 m/s only 2-3 s ahead: the default tracker holds about the speed 0.4 s
    ahead; with urgent_slowdown_m_s below the 3 m/s drop the target is 7 m/s now (it brakes), above it
    nothing changes."""
    v = np.concatenate([np.full(12, 10.0), np.linspace(10.0, 7.0, 10)])
    plan = np.stack([np.zeros(22), np.cumsum(v * POINT_DT_S), v], 1)
    default = TrajectoryTracker(VEHICLES["car"]).act(plan, 10.0)
    assert default[2] == 0.0  # no brake: the plan's next 0.4 s are at 10 m/s
    urgent = TrajectoryTracker(VEHICLES["car"], gains_for(VEHICLES["car"], {"urgent_slowdown_m_s": 2.0})).act(plan, 10.0)
    assert urgent[2] > 0.2 and urgent[1] == 0.0
    calm = TrajectoryTracker(VEHICLES["car"], gains_for(VEHICLES["car"], {"urgent_slowdown_m_s": 3.5})).act(plan, 10.0)
    assert calm == pytest.approx(default)
    with pytest.raises(ValueError, match="urgent_slowdown_m_s must be > 0"):
        gains_for(VEHICLES["car"], {"urgent_slowdown_m_s": 0.0})


def test_commit_stop_brakes_a_hedged_stop_at_its_deceleration():
    """A plan holding 10 m/s for 2 s and then slowing to 1.6 m/s (a hedged stop: the expert's would end at
    rest): the default tracker does not brake (its next 0.4 s are at 10 m/s); with commit_stop_end_speed_m_s
    above the plan's last speed it brakes at commit_stop_decel_m_s2 at least, below it nothing changes;
    at walking pace (below pull_away_speed_m_s) the tracker is left to the plan."""
    v = np.concatenate([np.full(14, 10.0), np.linspace(10.0, 1.6, 8)])
    plan = np.stack([np.zeros(22), np.cumsum(v * POINT_DT_S), v], 1)
    car = VEHICLES["car"]
    default = TrajectoryTracker(car).act(plan, 10.0)
    assert default[2] == 0.0
    commit = TrajectoryTracker(car, gains_for(car, {"commit_stop_end_speed_m_s": 2.0}))
    assert commit.gains.commits_stop(plan, 10.0) and not commit.gains.commits_stop(plan, 1.5)
    braked = commit.act(plan, 10.0)
    assert braked[1] == 0.0
    decel = car.coast_decel_m_s2 + braked[2] * car.max_brake_m_s2  # the brake's deceleration [m/s^2]
    assert decel == pytest.approx(commit.gains.commit_stop_decel_m_s2, abs=0.2)
    harder = TrajectoryTracker(car, gains_for(car, {"commit_stop_end_speed_m_s": 2.0, "commit_stop_decel_m_s2": 6.0}))
    assert harder.act(plan, 10.0)[2] > braked[2]
    calm = TrajectoryTracker(car, gains_for(car, {"commit_stop_end_speed_m_s": 1.0})).act(plan, 10.0)
    assert calm == pytest.approx(default)
    slow = plan.copy()
    slow[:, 2] = np.minimum(slow[:, 2], 1.5)
    fresh = TrajectoryTracker(car, commit.gains)  # the PI's integral starts at zero, as the default's
    assert fresh.act(slow, 1.5) == pytest.approx(TrajectoryTracker(car).act(slow, 1.5))
    for bad in ({"commit_stop_end_speed_m_s": -1.0}, {"commit_stop_end_speed_m_s": float("inf")},
                {"commit_stop_decel_m_s2": 0.0}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            gains_for(car, bad)


def arc_plan(radius_m, v=10.0, straight_m=0.0):
    """A plan at v m/s: straight ahead for straight_m, then a left arc of radius_m (x right, y forward)."""
    d = v * POINT_DT_S * np.arange(1, 23)
    on_arc = np.maximum(d - straight_m, 0.0) / radius_m
    x = np.where(d < straight_m, 0.0, -radius_m * (1 - np.cos(on_arc)))
    y = np.where(d < straight_m, d, straight_m + radius_m * np.sin(on_arc))
    return np.stack([x, y, np.full(22, v)], 1)


def test_bend_limit_caps_the_target_at_the_plans_lateral_acceleration():
    """On a 20 m arc at 2 m/s^2 the bend's speed is sqrt(2 * 20) = 6.3 m/s, from the middle of the plan's
    first step (0.67 m ahead at 10 m/s) on; a bend 15 m ahead may be entered faster, by as much as
    braking at 2.5 m/s^2 over those 15 m loses; a straight plan and the default gains are not limited."""
    car = VEHICLES["car"]
    on = TrajectoryTracker(car, gains_for(car, {"max_lateral_accel_m_s2": 2.0}))
    first = 10.0 * POINT_DT_S / 2
    assert on.curve_speed(arc_plan(20.0)) == pytest.approx(math.sqrt(40.0 + 2 * 2.5 * first), rel=0.01)
    ahead = on.curve_speed(arc_plan(20.0, straight_m=15.0))
    assert ahead == pytest.approx(math.sqrt(40.0 + 2 * 2.5 * 15.0), rel=0.05)
    assert on.curve_speed(arc_plan(1e6)) > 50.0 and TrajectoryTracker(car).curve_speed(arc_plan(20.0)) == math.inf
    assert on.curve_speed(np.zeros((22, 3))) == math.inf  # standing still: no heading, no bend
    tight = on.curve_speed(arc_plan(2.0, v=3.0))  # a hairpin is not taken below min_curve_speed_m_s
    assert tight == pytest.approx(on.gains.min_curve_speed_m_s, rel=0.05)
    default, capped = TrajectoryTracker(car).act(arc_plan(20.0), 10.0), on.act(arc_plan(20.0), 10.0)
    assert default[2] == 0.0 and capped[2] > 0.1 and capped[1] == 0.0 and capped[0] == pytest.approx(default[0])
    for bad in ({"max_lateral_accel_m_s2": 0.0}, {"curve_window_m": 0.0}, {"curve_decel_m_s2": float("inf")},
                {"min_curve_speed_m_s": -1.0}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            gains_for(car, bad)


def test_turn_limit_holds_the_target_under_a_turn_command_only():
    """turn_max_speed_m_s: at 8 m/s on a straight 8 m/s plan the tracker brakes when told the command is
    a turn and the limit is 5 m/s, and holds its speed otherwise (no turn, or the default gains)."""
    car = VEHICLES["car"]
    plan = arc_plan(1e6, v=8.0)
    capped = TrajectoryTracker(car, gains_for(car, {"turn_max_speed_m_s": 5.0}))
    turning = capped.act(plan, 8.0, turning=True)
    assert turning[1] == 0.0 and turning[2] > 0.1
    for action in (capped.act(plan, 8.0), TrajectoryTracker(car).act(plan, 8.0, turning=True)):
        assert action[2] == 0.0, action
    with pytest.raises(ValueError, match="turn_max_speed_m_s must be > 0"):
        gains_for(car, {"turn_max_speed_m_s": 0.0})


def test_speed_scale_slows_the_plan_in_proportion_where_a_lower_cap_clips_it():
    """At 8 m/s on a plan that slows from 11 to 8 m/s, a cap at 8 m/s holds the speed (the slowdown is
    clipped away), while speed_scale 0.7 brakes (0.7 x the plan's 10.6 m/s 0.4 s ahead = 7.4) and holds 7.7 on an
    11 m/s cruise."""
    car = VEHICLES["car"]
    plan = arc_plan(1e6, v=11.0)
    plan[:, 2] = np.linspace(11.0, 8.0, len(plan))
    scaled = TrajectoryTracker(car, gains_for(car, {"speed_scale": 0.7}))
    capped = TrajectoryTracker(car, gains_for(car, {"max_speed_m_s": 8.0}))
    assert scaled.act(plan, 8.0)[2] > 0.0 and capped.act(plan, 8.0)[2] == 0.0
    assert scaled.act(arc_plan(1e6, v=11.0), 7.7)[2] == 0.0  # 0.7 x 11 = 7.7: no braking at 7.7 m/s
    with pytest.raises(ValueError, match="speed_scale must be in \\(0, 1\\]"):
        gains_for(car, {"speed_scale": 1.5})


def test_tracker_overrides_are_checked_by_name_and_value():
    with pytest.raises(ValueError, match="unknown tracker gains \\['profile_brake'\\]"):
        gains_for(VEHICLES["car"], {"profile_brake": 1.0})
    with pytest.raises(ValueError, match="profile_decel_min_m_s2 must be >= 0"):
        gains_for(VEHICLES["car"], {"profile_decel_min_m_s2": -1.0})
    moto = gains_for(VEHICLES["motorcycle"], {"profile_decel_min_m_s2": 1.0})
    assert moto.profile_decel_min_m_s2 == 1.0 and moto.plan_origin_m < -1.0  # the vehicle's own gains kept


@pytest.mark.parametrize("speed", [0.0, 2.0, 8.0])
def test_a_plan_from_another_cameras_origin_is_not_driven_back_along(speed):
    """The motorcycle's tracker shifts a car-trained plan 1.55 m back (the cameras' mounts differ). A
    straight plan stays straight at any speed: from rest its first points lie behind the vehicle, and
    pursuing them (the look-ahead measured along the plan from the vehicle, back and forth) gave full
    lock."""
    tracker = TrajectoryTracker(VEHICLES["motorcycle"])
    assert tracker.gains.plan_origin_m < -1.0
    t = np.arange(1, 23)[:, None] * POINT_DT_S
    v = max(speed, 3.0)
    straight = np.hstack([np.zeros((22, 1)), v * t, np.full((22, 1), v)])
    assert abs(tracker.act(straight, speed)[0]) < 1e-6
    left = straight.copy()
    left[:, 0] = -0.05 * left[:, 1] ** 2
    assert 0.0 < tracker.act(left, speed)[0] < 1.0
    assert -1.0 < tracker.act(left * [-1, 1, 1], speed)[0] < 0.0


@pytest.fixture(scope="module")
def checkpoints():
    torch.manual_seed(0)
    out = {}
    for name in ("vtgnet", "cilrs_pp"):
        cfg = tiny_config(name)
        model = get_model(name).make(cfg)
        out[name] = str(save_checkpoint(scratch_dir(name) / "best.pt", name, cfg, model))
    return out


@pytest.mark.parametrize("agent, model", [("trajectory", "vtgnet"), ("vtgnet", "vtgnet"), ("cilrs", "cilrs_pp")])
def test_learned_agents_drive_the_env(checkpoints, agent, model):
    drv = make_agent(agent, checkpoint=checkpoints[model])
    env = gym.make("vtg_gym/Drive-v0", vehicle="motorcycle", route_length_m=(60, 100))
    try:
        obs, info = env.reset(seed=0)
        drv.reset(EpisodeDescription.of(env))
        for _ in range(30):
            a = drv.act(obs, info)
            assert a.shape == (3,) and a.dtype == np.float32 and np.all(np.isfinite(a))
            assert -1 <= a[0] <= 1 and 0 <= a[1] <= 1 and 0 <= a[2] <= 1
            obs, _, term, trunc, info = env.step(a)
            if term or trunc:
                break
        if model == "vtgnet":
            assert drv.tracker.spec.name == "motorcycle"  # the tracker of the vehicle it was told of
            assert drv.last_plan.shape == (22, 3) and drv.last_uncertainty > 0
            assert drv.last_attention.shape == (12,) and abs(drv.last_attention.sum() - 1) < 1e-5  # a softmax
    finally:
        env.close()


@pytest.mark.parametrize("side, sign", [("left", 1.0), ("right", -1.0), ("straight", 0.0)])
def test_trajectory_agent_drives_where_its_plan_says(checkpoints, side, sign):
    """The agent's glue, not just its shapes: a planner that plans an arc to one side at 6 m/s (x right
    in the plan), or straight ahead, makes the vehicle pull away to about that speed and turn that way."""
    from agents.trajectory.output import TrajectoryOutput

    t = POINT_DT_S * np.arange(1, 23)
    radius = 25.0
    ang = 6.0 * t / radius
    x_right = -sign * radius * (1 - np.cos(ang))
    plan = np.stack([x_right, radius * np.sin(ang) if sign else 6.0 * t, np.full_like(t, 6.0)], axis=1)
    # the same arc from wherever the vehicle is, every step: no world path that plan fusion could hold
    drv = make_agent("vtgnet", checkpoint=checkpoints["vtgnet"], plan_fusion_s=0.0)
    drv.planner.step = lambda *a: TrajectoryOutput(torch.tensor(plan[None], dtype=torch.float32), None, None)
    speed, turned = _drive_from_rest(drv, 60)  # 4 s
    assert 4.5 < speed < 7.0
    if sign:  # about 0.4 rad: 4 s from rest, re-planned every step from the vehicle's own heading
        assert 0.2 < sign * turned < 1.2, turned
    else:
        assert abs(turned) < 0.02, turned


def _drive_from_rest(drv, steps: int) -> tuple[float, float]:
    """Drive ``drv`` ``steps`` control steps from rest on a default route (no off-route end): its final
    speed [m/s] and how far it turned, left positive [rad]."""
    env = gym.make("vtg_gym/Drive-v0", camera={"height": 16, "width": 24}, off_route_m=0.0)
    try:
        obs, info = env.reset(seed=0)
        drv.reset(env)
        yaw0 = float(obs["odometry"][2])
        for _ in range(steps):
            obs, _, term, trunc, info = env.step(drv.act(obs, info))
            assert not (term or trunc), info.get("outcome")
        return float(info["speed"]), math.remainder(float(obs["odometry"][2]) - yaw0, 2 * math.pi)
    finally:
        env.close()


def test_a_speed_model_sets_the_speed_and_the_first_model_the_path(checkpoints):
    """speed_checkpoint: the vehicle turns along the first model's arc (6 m/s) at the second model's
    speed (3 m/s, planned straight ahead); both planners run every step and reset with the agent; the
    traced slowest point is the speed model's."""
    from agents.trajectory.output import TrajectoryOutput

    t = POINT_DT_S * np.arange(1, 23)
    ang = 6.0 * t / 25.0
    arc = np.stack([-25.0 * (1 - np.cos(ang)), 25.0 * np.sin(ang), np.full_like(t, 6.0)], axis=1)
    slow = np.stack([np.zeros_like(t), 3.0 * t, np.full_like(t, 3.0)], axis=1)
    drv = make_agent("vtgnet", checkpoint=checkpoints["vtgnet"], speed_checkpoint=checkpoints["vtgnet"])
    calls = {"path": 0, "speed": 0, "resets": 0}

    def planner(plan, key):
        def step(*a):
            calls[key] += 1
            return TrajectoryOutput(torch.tensor(plan[None], dtype=torch.float32), None, None)
        return step

    drv.planner.step, drv.speed_planner.step = planner(arc, "path"), planner(slow, "speed")
    drv.speed_planner.reset = lambda: calls.__setitem__("resets", calls["resets"] + 1)
    speed, turned = _drive_from_rest(drv, 75)  # 5 s
    assert 2.5 < speed < 3.5 and turned > 0.15, (speed, turned)
    assert calls == {"path": 75, "speed": 75, "resets": 1}
    assert drv.signals()["plan_min_speed_m_s"] == pytest.approx(3.0)
    np.testing.assert_allclose(drv.last_plan, arc, atol=1e-5)  # the path traced and drawn: the first model's


def test_cautious_speed_lowers_the_plan_by_its_predicted_sigma(checkpoints):
    """cautious_sigmas=k: the tracker gets max(v - k sigma_v, 0), the path unchanged; a plan without
    uncertainty is an error; a negative k is refused."""
    from agents.trajectory.output import TrajectoryOutput

    t = POINT_DT_S * np.arange(1, 23)
    plan = np.stack([np.zeros(22), 8.0 * t, np.full(22, 8.0)], 1)
    log_var = np.zeros((22, 3))
    log_var[:, 2] = 2 * np.log(np.linspace(0.5, 5.0, 22))  # sigma_v from 0.5 to 5 m/s
    out = TrajectoryOutput(torch.tensor(plan[None], dtype=torch.float32), torch.tensor(log_var[None], dtype=torch.float32), None)
    tracked = []
    drv = make_agent("vtgnet", checkpoint=checkpoints["vtgnet"], cautious_sigmas=2.0)
    drv.planner.step = lambda *a: out
    drv.reset(EpisodeDescription(vehicle=VEHICLES["car"], dt_s=1 / 15, camera=CameraConfig(), camera_enabled=True,
                                 privileged_info=False, observation_space=None, action_space=None))
    drv.tracker.act = lambda traj, speed, yaw_rate, speed_plan, **kw: tracked.append(speed_plan) or np.zeros(3, np.float32)
    obs = {"image": np.zeros((88, 200, 3), np.uint8), "speed": np.array([8.0]), "command": 2,
           "odometry": np.zeros(3)}
    drv.act(obs, {})
    np.testing.assert_allclose(tracked[0][:, 2], np.maximum(8.0 - 2.0 * np.linspace(0.5, 5.0, 22), 0.0), atol=1e-4)
    np.testing.assert_allclose(tracked[0][:, :2], plan[:, :2], atol=1e-5)
    assert drv.last_plan[0, 2] == pytest.approx(8.0)  # the plan as the model gave it is what is traced
    drv.planner.step = lambda *a: TrajectoryOutput(out.trajectory, None, None)
    with pytest.raises(ValueError, match="needs a model that predicts its uncertainty"):
        drv.act(obs, {})
    with pytest.raises(ValueError, match="cautious_sigmas must be >= 0"):
        make_agent("vtgnet", checkpoint=checkpoints["vtgnet"], cautious_sigmas=-1.0)


@pytest.mark.parametrize("command, turning", [(0, True), (1, True), (2, False)])
def test_the_agent_tells_the_tracker_when_the_command_is_a_turn(checkpoints, command, turning):
    """The observation's command (0 left, 1 right, 2 straight) reaches the tracker as ``turning``, so a
    tracker's turn_max_speed_m_s brakes a car at 8 m/s under a turn command and not on the straight."""
    from agents.trajectory.output import TrajectoryOutput

    plan = arc_plan(1e6, v=8.0)
    drv = make_agent("vtgnet", checkpoint=checkpoints["vtgnet"], tracker={"turn_max_speed_m_s": 5.0})
    drv.planner.step = lambda *a: TrajectoryOutput(torch.tensor(plan[None], dtype=torch.float32), None, None)
    drv.reset(EpisodeDescription(vehicle=VEHICLES["car"], dt_s=1 / 15, camera=CameraConfig(), camera_enabled=True,
                                 privileged_info=False, observation_space=None, action_space=None))
    obs = {"image": np.zeros((88, 200, 3), np.uint8), "speed": np.array([8.0]), "command": command,
           "odometry": np.zeros(3)}
    assert bool(drv.act(obs, {})[2] > 0.1) is turning


def test_wrong_kind_of_checkpoint_is_a_clear_error(checkpoints):
    with pytest.raises(ValueError, match="use --agent vtgnet"):
        make_agent("cilrs", checkpoint=checkpoints["vtgnet"])
    with pytest.raises(ValueError, match="use --agent cilrs"):
        make_agent("vtgnet", checkpoint=checkpoints["cilrs_pp"])


@pytest.mark.slow
def test_benchmark_runs_a_learned_agent(checkpoints, tmp_path):
    from vtg_gym.benchmark import main

    rc = main(["--agent", "vtgnet", "--agent-kwargs", json.dumps({"checkpoint": checkpoints["vtgnet"]}),
               "--tasks", "NewVehicleTown-Empty", "--episodes-per-task", "5", "--route-length", "40", "60",
               "--workers", "1", "--out", str(tmp_path), "--quiet"])
    assert rc == 0
    res = json.loads((tmp_path / "results.json").read_text())
    assert res["NewVehicleTown-Empty"]["episodes"] == 5
    ep = json.loads((tmp_path / "episodes" / "NewVehicleTown-Empty" / "ep_0000.json").read_text())
    trace = ep["trace"]
    assert len(trace["sigma_m"]) == len(trace["time_s"]) == ep["steps"] and all(s > 0 for s in trace["sigma_m"])
    assert trace["safe_stop"] == [0.0] * ep["steps"]
    assert len(trace["sigma_lat_m"]) == ep["steps"] and all(s > 0 for s in trace["sigma_lat_m"])
    assert len(trace["sigma_v_m_s"]) == ep["steps"] and all(s > 0 for s in trace["sigma_v_m_s"])
    jumps = trace["plan_jump_m"]
    assert jumps[0] is None and len(jumps) == ep["steps"] and all(j >= 0 for j in jumps[1:])
    assert len(trace["brake"]) == ep["steps"] and all(0.0 <= b <= 1.0 for b in trace["brake"])
    assert len(trace["plan_min_speed_m_s"]) == ep["steps"] and all(v is not None for v in trace["plan_min_speed_m_s"])


@pytest.mark.parametrize("raw, applied", [((0.1, 0.9, 0.0003), (0.1, 0.9, 0.0)),   # regression's tiny brake: none
                                          ((0.0, 0.3, 0.6), (0.0, 0.3, 0.6)),      # a real brake passes
                                          ((0.0, 0.7, 0.4), (0.0, 0.7, 0.0))])     # throttle larger: no brake
def test_control_agent_brake_rule_lets_the_car_pull_away(checkpoints, raw, applied):
    from agents.cilrs.model import ControlOutput

    drv = make_agent("cilrs", checkpoint=checkpoints["cilrs_pp"])
    drv.model = lambda *a: ControlOutput(torch.tensor([raw]), torch.zeros(1), torch.zeros(1))
    env = gym.make("vtg_gym/Drive-v0", camera={"height": 16, "width": 24})
    try:
        obs, info = env.reset(seed=0)
        drv.reset(env)
        np.testing.assert_allclose(drv.act(obs, info), applied, atol=1e-6)
        if applied == (0.1, 0.9, 0.0):
            for _ in range(15):
                obs, _, _, _, info = env.step(drv.act(obs, info))
            assert info["speed"] > 1.0  # with the raw brake it would stand still
    finally:
        env.close()


def _straight_plan(v=8.0, x_right=0.0):
    t = POINT_DT_S * np.arange(1, 23)
    return np.stack([np.full_like(t, x_right), v * t, np.full_like(t, v)], axis=1)


def test_plan_fusion_keeps_a_plan_that_the_motion_agrees_with():
    """Driving on along consistent plans, the blend is the plan itself: the earlier plans, moved by the
    odometry and re-timed by the step that passed, lie on the new one; off (0), it is returned as is."""
    from agents.closed_loop.plan_fusion import PlanFusion

    v, dt, yaw = 8.0, 1 / 15, 0.7
    fusion = PlanFusion(0.5, dt, plan_origin_m=-1.5)
    heading = np.array([math.cos(yaw), math.sin(yaw)])
    for k in range(20):
        x, y = v * dt * k * heading
        fused = fusion.update(_straight_plan(v), x, y, yaw)
        np.testing.assert_allclose(fused, _straight_plan(v), atol=1e-9)
    np.testing.assert_array_equal(PlanFusion(0.0, dt).update(_straight_plan(v) + 1.0, 3.0, 4.0, 1.0),
                                  _straight_plan(v) + 1.0)


def test_plan_fusion_holds_the_path_planned_before_a_kick():
    """After a kick 0.6 m to the left, the new plan runs straight on from there (a network that plans
    from its new pose); the blend keeps (1 - alpha) of the lane's path, so it lies to the right of the
    new plan by that share of 0.6 m, and its speeds are the new plan's."""
    from agents.closed_loop.plan_fusion import PlanFusion

    v, dt = 8.0, 1 / 15
    fusion = PlanFusion(0.3, dt)
    for k in range(10):
        fusion.update(_straight_plan(v), 0.0, v * dt * k, math.pi / 2)  # north along x = 0
    kicked = _straight_plan(5.0)  # the new plan: straight on from x = -0.6, slower
    fused = fusion.update(kicked, -0.6, v * dt * 10, math.pi / 2)
    alpha = 1 - math.exp(-dt / 0.3)
    np.testing.assert_allclose(fused[:, 0], (1 - alpha) * 0.6, atol=1e-9)  # x right: towards the lane
    np.testing.assert_array_equal(fused[:, 2], kicked[:, 2])
    with pytest.raises(ValueError, match="time_constant_s must be >= 0"):
        PlanFusion(-1.0, dt)


def test_the_agent_steers_along_the_fused_path(checkpoints):
    """With plan_fusion_s the tracker steers along the blend: after plans straight ahead, a plan 1 m to
    the left steers the car less far left than the same plan without fusion; a bad value fails at once."""
    from agents.trajectory.output import TrajectoryOutput

    desc = EpisodeDescription(vehicle=VEHICLES["car"], dt_s=1 / 15, camera=CameraConfig(), camera_enabled=True,
                              privileged_info=False, observation_space=None, action_space=None)
    steer = {}
    for tau in (0.0, 0.5):
        drv = make_agent("vtgnet", checkpoint=checkpoints["vtgnet"], plan_fusion_s=tau)
        plans = iter([_straight_plan()] * 5 + [_straight_plan(x_right=-1.0)])
        drv.planner.step = lambda *a: TrajectoryOutput(torch.tensor(next(plans)[None], dtype=torch.float32), None, None)
        drv.reset(desc)
        for k in range(6):
            obs = {"image": np.zeros((88, 200, 3), np.uint8), "speed": np.array([8.0]), "command": 2,
                   "odometry": np.array([8.0 * k / 15, 0.0, 0.0])}
            a = drv.act(obs, {})
        steer[tau] = float(a[0])
    assert steer[0.0] > steer[0.5] > 0.0, steer  # left positive
    with pytest.raises(ValueError, match="plan_fusion_s must be >= 0"):
        make_agent("vtgnet", checkpoint=checkpoints["vtgnet"], plan_fusion_s=-0.1)

