"""The [steer, accel] action (vtg_gym.wrappers.steer_accel): the mapping keeps the vehicle's brake-wins
rule, the wrapped env drives as the pedal env does, the expert labels in it, and an SB3 model of it
drives the benchmark's pedal env."""

import gymnasium as gym
import numpy as np
import pytest

import vtg_gym  # noqa: F401
from vtg_gym.wrappers.steer_accel import ACCEL_SPACE, SteerAccel, from_pedals, is_accel_space, to_pedals

ROUTE = {"route_length_m": (60.0, 90.0), "traffic": "empty"}


def test_the_mapping_and_its_inverse_on_what_the_vehicle_does():
    np.testing.assert_array_equal(to_pedals([0.3, 0.5]), np.float32([0.3, 0.5, 0.0]))
    np.testing.assert_array_equal(to_pedals([-0.2, -0.25]), np.float32([-0.2, 0.0, 0.25]))
    # A tiny positive accel is a tiny throttle, never a brake: the trap of the pedal action.
    assert to_pedals([0.0, 1e-4])[2] == 0.0
    # A brake above 0 wins over the throttle (vtg_gym/vehicles/vehicle.py): the label is the brake.
    np.testing.assert_array_equal(from_pedals([0.1, 1.0, 0.003]), np.float32([0.1, -0.003]))
    np.testing.assert_array_equal(from_pedals([0.1, 0.7, 0.0]), np.float32([0.1, 0.7]))
    batch = np.float32([[0.0, 0.2, 0.0], [0.5, 0.0, 0.9]])
    np.testing.assert_array_equal(to_pedals(from_pedals(batch)), batch)
    with pytest.raises(ValueError, match=r"shape \(2,\) \[steer, accel\]"):
        to_pedals([0.0, 0.1, 0.0])
    with pytest.raises(ValueError, match=r"shape \(3,\) \[steer, throttle, brake\]"):
        from_pedals([0.0, 0.1])
    assert is_accel_space(ACCEL_SPACE) and not is_accel_space(gym.spaces.Box(-1, 1, (3,), np.float32))


def test_the_wrapped_env_drives_as_the_pedal_env():
    base = gym.make("vtg_gym/Drive-v0", observation="state", **ROUTE)
    wrapped = SteerAccel(gym.make("vtg_gym/Drive-v0", observation="state", **ROUTE))
    assert wrapped.action_space == ACCEL_SPACE
    a, _ = base.reset(seed=4)
    b, _ = wrapped.reset(seed=4)
    rng = np.random.default_rng(0)
    for _ in range(40):
        act = rng.uniform(-1, 1, 2).astype(np.float32)
        a, *_ = base.step(to_pedals(act))
        b, *_, info = wrapped.step(act)
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(info["action_applied"], to_pedals(act))
    base.close()
    wrapped.close()
    with pytest.raises(ValueError, match="steer, throttle, brake"):
        SteerAccel(gym.make("CartPole-v1"))


def test_the_expert_labels_in_steer_accel_and_drives_through_it():
    from stable_baselines3.common.vec_env import DummyVecEnv

    from vtg_gym.expert.sb3 import ExpertPolicy

    venv = DummyVecEnv([lambda: SteerAccel(gym.make("vtg_gym/Drive-v0", observation="state", **ROUTE))])
    expert = ExpertPolicy(venv)
    assert expert.action_space == ACCEL_SPACE
    venv.seed(0)  # an unseeded reset draws its route from OS entropy: a route without a brake would fail
    obs = venv.reset()
    outcome, braked = None, 0
    for _ in range(2000):
        action, _ = expert.predict(obs)
        assert action.shape == (1, 2)
        braked += int(action[0, 1] < 0)
        obs, _, done, infos = venv.step(action)
        if done[0]:
            outcome = infos[0]["outcome"]
            break
    venv.close()
    assert outcome == "success" and braked > 0  # it brakes (at the goal) in accel < 0


def test_an_sb3_model_of_steer_accel_drives_the_pedal_env(tmp_path):
    from stable_baselines3 import PPO

    from vtg_gym.sb3_agent import SB3Agent

    train_env = SteerAccel(gym.make("vtg_gym/Drive-v0", observation="state", **ROUTE))
    model = PPO("MlpPolicy", train_env, n_steps=8, batch_size=8, n_epochs=1, seed=0, device="cpu")
    model.save(tmp_path / "accel")
    train_env.close()
    agent = SB3Agent(str(tmp_path / "accel.zip"))
    env = gym.make("vtg_gym/Drive-v0", observation="state", **ROUTE)
    obs, info = env.reset(seed=1)
    agent.reset(env)  # the pedal env fits a steer/accel model
    action = agent.act(obs, info)
    expected, _ = model.predict(obs, deterministic=True)
    np.testing.assert_allclose(action, to_pedals(expected), rtol=1e-6)
    assert action.shape == (3,)
    env.close()


def test_the_wrapped_env_is_rebuilt_from_its_spec():
    """gymnasium records SteerAccel (and AddNoise, with its options as plain values) in the spec, so
    ``gym.make(env.spec)`` rebuilds the whole stack, and the spec writes as JSON."""
    import json

    from vtg_gym.wrappers import AddNoise

    env = SteerAccel(AddNoise(gym.make("vtg_gym/Drive-v0", observation="state"), period_s=1.5, seed=4))
    names = [w.name for w in env.spec.additional_wrappers]
    assert names[-2:] == ["AddNoise", "SteerAccel"]
    assert json.loads(env.spec.to_json())["additional_wrappers"][-2]["kwargs"]["period_s"] == 1.5
    rebuilt = gym.make(env.spec)
    assert isinstance(rebuilt, SteerAccel) and isinstance(rebuilt.env, AddNoise)

    def noise(e):
        e.reset(seed=3)
        return [e.step(np.array([0.0, 0.5], np.float32))[4]["noise_steer"] for _ in range(40)]

    first, second = noise(env), noise(rebuilt)
    assert max(abs(x) for x in first) > 0.1 and first == second
    env.close()
    rebuilt.close()
