"""Same seed, same actions: the same observations, bit for bit."""

import gymnasium as gym
import numpy as np

import vtg_gym  # noqa: F401


def rollout(env, seed, actions):
    obs, info = env.reset(seed=seed)
    frames, infos = [obs["image"].copy()], [info]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        frames.append(obs["image"].copy())
        infos.append(info)
        if term or trunc:
            break
    return np.stack(frames), infos


def same_info(a, b):
    assert a.keys() == b.keys()
    for k in a:
        if isinstance(a[k], np.ndarray):
            np.testing.assert_array_equal(a[k], b[k])
        else:
            assert a[k] == b[k], k


def test_two_envs_same_seed_are_bit_identical_for_200_steps():
    rng = np.random.default_rng(0)
    actions = np.stack([rng.uniform(-0.3, 0.3, 200), rng.uniform(0.3, 0.8, 200), np.zeros(200)], 1).astype(np.float32)
    e1, e2 = gym.make("vtg_gym/Drive-v0"), gym.make("vtg_gym/Drive-v0")
    try:
        f1, i1 = rollout(e1, 11, actions)
        f2, i2 = rollout(e2, 11, actions)
        assert len(f1) == len(f2) and len(f1) > 50
        np.testing.assert_array_equal(f1, f2)
        for a, b in zip(i1, i2):
            same_info(a, b)
        # Reusing an env: another episode in between does not change what a seed gives.
        rollout(e1, 12, actions[:30])
        f3, _ = rollout(e1, 11, actions)
        np.testing.assert_array_equal(f1, f3)
    finally:
        e1.close()
        e2.close()


def test_another_seed_gives_another_route():
    env = gym.make("vtg_gym/Drive-v0")
    try:
        routes = []
        for seed in (1, 2, 3):
            env.reset(seed=seed)
            routes.append(env.unwrapped.route.xy)
        assert not np.array_equal(routes[0][:5], routes[1][:5]) or len(routes[0]) != len(routes[1])
        assert not np.array_equal(routes[1][:5], routes[2][:5]) or len(routes[1]) != len(routes[2])
    finally:
        env.close()
