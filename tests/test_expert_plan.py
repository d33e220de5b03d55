"""The expert's plan (``vtg_gym.expert.plan``): the trajectory label in any state, and the tracker check
(the plan, tracked like a network's plan, reaches the goal on every benchmark task)."""

import gymnasium as gym
import numpy as np
import pytest

import vtg_gym  # noqa: F401
from agents.closed_loop import ExpertPlanAgent
from agents.data.windows import episode_windows
from vtg_gym.benchmark.tasks import TASKS, task_episodes
from vtg_gym.jobs.envs import EnvCache
from vtg_gym.expert import ExpertAgent
from vtg_gym.wrappers.add_noise import NoiseConfig


def drive_expert(env, seed, steps):
    obs, info = env.reset(seed=seed)
    expert = ExpertAgent()
    expert.reset(env)
    plans, poses = [], []
    for _ in range(steps):
        a = expert.act(obs, info)
        plans.append(expert.plan())
        poses.append((info["position"][:2].copy(), info["yaw"], info["speed"]))
        obs, _, term, trunc, info = env.step(a)
        if term or trunc:
            break
    return np.array(plans), poses


def test_plan_needs_a_decision_first():
    env = gym.make("vtg_gym/Drive-v0", camera_enabled=False)
    try:
        env.reset(seed=0)
        expert = ExpertAgent()
        expert.reset(env)
        with pytest.raises(RuntimeError, match="act"):
            expert.plan()
    finally:
        env.close()


def test_plan_pulls_away_from_rest_then_cruises_straight():
    env = gym.make("vtg_gym/Drive-v0", camera_enabled=False, route_length_m=(300, 400))
    try:
        plans, poses = drive_expert(env, seed=0, steps=60)  # seed 0: the first 60 m are straight
    finally:
        env.close()
    first = plans[0]
    assert first.shape == (22, 3) and first.dtype == np.float32
    assert poses[0][2] < 0.1 and first[-1, 2] > 8.0           # from rest, it plans to speed up at 3 m/s^2
    assert np.all(np.diff(first[:, 1]) >= -1e-6)               # forward, never backwards
    assert np.all(np.abs(first[:, 0]) < 0.05)                  # the route starts straight: no lateral drift
    cruise = plans[-1]
    assert cruise[-1, 2] == pytest.approx(40 / 3.6, abs=0.6)   # 3 s later it plans the cruise speed


def test_plan_matches_what_the_expert_then_drives():
    """Without noise or traffic the expert drives its plan: the plan at t against the real future."""
    env = gym.make("vtg_gym/Drive-v0", camera_enabled=False, route_length_m=(300, 400))
    try:
        plans, poses = drive_expert(env, seed=5, steps=400)
    finally:
        env.close()
    pos = np.array([p[0] for p in poses])
    yaw = np.array([p[1] for p in poses])
    speed = np.array([p[2] for p in poses])
    w = episode_windows(np.hstack([pos, np.zeros((len(pos), 1))]), yaw, speed, np.zeros(len(pos), bool))
    ok = w.valid
    err = np.linalg.norm(plans[ok, :, :2] - w.future[ok, :, :2], axis=-1)
    assert ok.sum() > 300
    assert err.mean() < 0.5 and np.abs(plans[ok, :, 0] - w.future[ok, :, 0]).mean() < 0.15
    assert np.abs(plans[ok, :, 2] - w.future[ok, :, 2]).mean() < 0.5


def test_plan_leads_back_to_the_lane_after_a_perturbation():
    env = gym.make("vtg_gym/Drive-v0", camera_enabled=False, route_length_m=(300, 400))
    try:
        obs, info = env.reset(seed=0)  # seed 0: the first 60 m are straight
        expert = ExpertAgent()
        expert.reset(env)
        for t in range(80):  # cruise, then 12 steps of hard right steer
            a = expert.act(obs, info)
            if t >= 68:
                a = np.array([-0.4, a[1], a[2]], np.float32)
            obs, _, _, _, info = env.step(a)
        offset = info["lane_offset_m"]
        expert.act(obs, info)
        plan = expert.plan()
    finally:
        env.close()
    assert offset < -0.5                      # off to the right of the lane centre
    assert plan[-1, 0] < plan[3, 0] - 0.3     # the plan heads back left (x is to the right)


@pytest.mark.parametrize("task", list(TASKS))
def test_tracked_plan_reaches_the_goal_on_every_task(task):
    """The tracker check: a perfect trajectory network (the expert's plan) drives every benchmark task."""
    envs = EnvCache()
    try:
        for ep in task_episodes(task, 2, seed=0):
            s = ep.spec
            env = envs.get(NoiseConfig.benchmark(period_s=5.0), town=s.town, vehicle=s.vehicle, traffic=s.traffic,
                           camera_enabled=False, route_length_m=(150.0, 250.0))
            obs, info = env.reset(seed=s.seed, options={"weather": s.weather})
            agent = ExpertPlanAgent()
            agent.reset(env)
            while True:
                obs, _, term, trunc, info = env.step(agent.act(obs, info))
                if term or trunc:
                    break
            assert info["outcome"] == "success", (task, s.seed, info["outcome"], info["collision"])
            assert info["noise_events"] > 0
    finally:
        envs.close()
