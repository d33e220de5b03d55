"""The expert as an SB3 policy (for imitation's DAgger): right shapes, and it drives."""

import gymnasium as gym
import numpy as np

import vtg_gym  # noqa: F401


def test_expert_policy_drives_a_dummy_vec_env():
    from stable_baselines3.common.vec_env import DummyVecEnv
    from imitation.data import rollout

    from vtg_gym.expert.sb3 import ExpertPolicy

    venv = DummyVecEnv([lambda: gym.make("vtg_gym/Drive-v0", camera_enabled=False, route_length_m=(60.0, 90.0),
                                         camera={"height": 16, "width": 32})])
    policy = ExpertPolicy(venv)
    assert policy.observation_space == venv.observation_space and policy.action_space == venv.action_space
    trajs = rollout.generate_trajectories(policy, venv, rollout.make_sample_until(min_episodes=1),
                                          rng=np.random.default_rng(0))
    venv.close()
    assert trajs[0].acts.shape[1] == 3 and len(trajs[0].acts) > 50
    assert trajs[0].infos[-1]["outcome"] == "success"
