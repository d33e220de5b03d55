"""The expert as a function of (obs, info): ``privileged_info=True`` puts its inputs into ``info``, and
the expert driven from those infos (in another process, through VecEnv wrappers) acts exactly as the
in-process expert that reads the env itself."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import vtg_gym  # noqa: F401
from vtg_gym.envs.privileged_info import PRIVILEGED_KEY, route_from_info, state_from_info
from vtg_gym.expert.agent import ExpertAgent

# Short routes so that a few hundred steps cross episode boundaries (auto-resets under a VecEnv).
OPTIONS = dict(traffic="dynamic", observation="state", route_length_m=(60.0, 120.0), privileged_info=True)


def _make(**extra):
    return gym.make("vtg_gym/Drive-v0", **{**OPTIONS, **extra})


def test_privileged_info_holds_the_experts_inputs_and_changes_nothing_else():
    on, off = _make(), _make(privileged_info=False)
    expert = ExpertAgent()
    obs_on, info = on.reset(seed=4)
    obs_off, info_off = off.reset(seed=4)
    assert PRIVILEGED_KEY not in info_off
    expert.reset(on)
    base = on.unwrapped
    for step in range(120):
        data = info[PRIVILEGED_KEY]
        st = state_from_info(data)
        truth = base.privileged()
        np.testing.assert_array_equal(route_from_info(data).xy, base.route.xy)
        np.testing.assert_array_equal(st.ego.position, truth.ego.position)
        assert st.route_progress_m == truth.route_progress_m
        assert [(o.kind, o.position, o.path) for o in st.obstacles] == [(o.kind, o.position, o.path) for o in truth.obstacles]
        # The route ahead starts where the ego is and is 0.5 m apart.
        assert np.linalg.norm(data["route_ahead_xy"][0] - data["ego_position"][:2]) < 3.0
        assert data["obstacles_path_start"][-1] == len(data["obstacles_path_xy"])
        a = expert.act(obs_on, None)
        obs_on, r_on, term, trunc, info = on.step(a)
        obs_off, r_off, *_ = off.step(a)
        np.testing.assert_array_equal(obs_on, obs_off)
        assert r_on == r_off
        if term or trunc:
            break
    assert len(st.obstacles) > 0, "dynamic traffic: the test should see other road users"
    on.close()
    off.close()


def _in_process_actions(seed: int, steps: int) -> list[np.ndarray]:
    env = _make(privileged_info=False)
    expert = ExpertAgent()
    env.reset(seed=seed)
    expert.reset(env)
    actions = []
    for _ in range(steps):
        a = expert.act(None, None)
        actions.append(a)
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
            expert.reset(env)
    env.close()
    return actions


@pytest.mark.slow
def test_expert_from_info_under_subprocvecenv_equals_the_in_process_expert_step_for_step():
    from stable_baselines3.common.vec_env import SubprocVecEnv, VecMonitor

    from vtg_gym.expert.sb3 import ExpertPolicy, LatestInfos

    steps, seed = 260, 7
    venv = VecMonitor(LatestInfos(SubprocVecEnv([_make, _make], start_method="spawn")))
    venv.seed(seed)
    expert = ExpertPolicy(venv)
    venv.reset()
    got, episodes = [], 0
    for _ in range(steps):
        actions, _ = expert.predict(None)
        got.append(actions)
        _, _, dones, _ = venv.step(actions)
        episodes += int(dones.sum())
    venv.close()
    assert episodes >= 2, "the run should cross episode boundaries"
    for i in range(2):
        want = _in_process_actions(seed + i, steps)
        np.testing.assert_array_equal(np.stack([g[i] for g in got]), np.stack(want))


def test_expert_without_privileged_inputs_says_how_to_get_them():
    env = _make(privileged_info=False)
    obs, info = env.reset(seed=0)
    with pytest.raises(RuntimeError, match="info without 'privileged'.*privileged_info=True"):
        ExpertAgent().act(obs, info)
    with pytest.raises(RuntimeError, match="privileged_info=True"):
        ExpertAgent().act(obs, None)
    env.close()


def test_expert_policy_refuses_a_subprocess_venv_without_latest_infos():
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from vtg_gym.expert.sb3 import ExpertPolicy

    venv = SubprocVecEnv([_make], start_method="spawn")
    try:
        with pytest.raises(TypeError, match="LatestInfos"):
            ExpertPolicy(venv)
    finally:
        venv.close()
