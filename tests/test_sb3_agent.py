"""SB3 models and SB3/imitation policies drive in the benchmark (``--agent sb3``)."""

import json

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import A2C, PPO, SAC, TD3

import vtg_gym  # noqa: F401  (registers the envs)
from vtg_gym.benchmark.cli import main
from vtg_gym.sb3_agent import SB3Agent, save_model

SMALL = {"camera": {"height": 40, "width": 48}}


@pytest.fixture(scope="module")
def env():
    e = gym.make("vtg_gym/Drive-v0", traffic="empty", **SMALL)
    yield e
    e.close()


@pytest.fixture(scope="module")
def ppo(env, tmp_path_factory):
    model = PPO("MultiInputPolicy", env, n_steps=8, batch_size=8, n_epochs=1, seed=0, device="cpu")
    model.learn(8)
    return model, save_model(model, tmp_path_factory.mktemp("ppo") / "model", SMALL)


def test_saved_model_drives_as_its_own_predict(env, ppo):
    model, path = ppo
    agent = SB3Agent(str(path))
    assert agent.algo == "ppo" and agent.needs_camera and agent.env_options == SMALL
    obs, info = env.reset(seed=3)
    agent.reset(env)
    for _ in range(3):
        action = agent.act(obs, info)
        expected, _ = model.predict(obs, deterministic=True)
        np.testing.assert_allclose(action, expected, rtol=1e-5, atol=1e-6)
        obs, _, _, _, info = env.step(action)


@pytest.mark.parametrize("algo_cls", [A2C, SAC, TD3])
def test_algorithm_read_from_a_plain_zip(env, tmp_path, algo_cls):
    kwargs = {} if algo_cls is A2C else {"buffer_size": 10}
    algo_cls("MultiInputPolicy", env, device="cpu", **kwargs).save(tmp_path / "m")
    agent = SB3Agent(str(tmp_path / "m.zip"))
    assert agent.algo == algo_cls.__name__.lower()
    assert agent.env_options == {"camera": {"height": 40, "width": 48}}  # read from the image space


def test_policy_files_saved_by_sb3_and_imitation(env, ppo, tmp_path):
    model, _ = ppo
    obs, info = env.reset(seed=1)
    expected, _ = model.policy.predict(obs, deterministic=True)
    model.policy.save(tmp_path / "policy.pt")  # SB3 BasePolicy.save (imitation's bc.policy.save)
    torch.save(model.policy, tmp_path / "whole.pt")  # imitation's util.save_policy
    for name in ("policy.pt", "whole.pt"):
        agent = SB3Agent(str(tmp_path / name))
        agent.reset(env)
        np.testing.assert_allclose(agent.act(obs, info), expected, rtol=1e-5, atol=1e-6)


def test_mismatched_env_and_bad_input_are_clear_errors(ppo, tmp_path):
    _, path = ppo
    agent = SB3Agent(str(path))
    wide = gym.make("vtg_gym/Drive-v0", traffic="empty", camera={"height": 44, "width": 100})
    with pytest.raises(ValueError, match=r"does not fit this env: 'image'"):
        agent.reset(wide)
    wide.close()
    with pytest.raises(ValueError, match="does not exist"):
        SB3Agent(str(tmp_path / "nope.zip"))
    with pytest.raises(ValueError, match="valid: ppo, a2c, sac, td3, ddpg"):
        SB3Agent(str(path), algo="dqn")
    (tmp_path / "junk.pt").write_bytes(b"not a model")
    with pytest.raises(ValueError, match="neither an SB3 model zip nor a saved SB3/imitation policy"):
        SB3Agent(str(tmp_path / "junk.pt"))


def test_benchmark_cli_runs_an_sb3_model(ppo, tmp_path):
    _, path = ppo
    out = tmp_path / "bench"
    rc = main(["--agent", "sb3", "--agent-kwargs", json.dumps({"path": str(path)}), "--tasks",
               "TrainingConditions-Empty", "--episodes-per-task", "1", "--workers", "1", "--route-length", "60", "80",
               "--out", str(out), "--quiet"])
    assert rc == 0
    results = json.loads((out / "results.json").read_text())
    cell = results["TrainingConditions-Empty"]
    assert cell["episodes"] == 1 and cell["success_rate"] == 0.0  # 8 steps of PPO do not drive


def test_state_observation_model_in_the_benchmark(tmp_path):
    env = gym.make("vtg_gym/Drive-v0", observation="state")
    model = PPO("MlpPolicy", env, n_steps=8, batch_size=8, n_epochs=1, seed=0, device="cpu")
    model.save(tmp_path / "ppo_state")
    env.close()
    agent = SB3Agent(str(tmp_path / "ppo_state.zip"))
    assert agent.env_options == {"observation": "state"} and not agent.needs_camera
    out = tmp_path / "bench"
    assert main(["--agent", "sb3", "--agent-kwargs", json.dumps({"path": str(tmp_path / "ppo_state.zip")}),
                 "--tasks", "NewVehicle-Empty", "--episodes-per-task", "1", "--workers", "1", "--route-length", "60",
                 "80", "--out", str(out), "--quiet"]) == 0
    assert json.loads((out / "results.json").read_text())["NewVehicle-Empty"]["episodes"] == 1


def test_a_model_of_an_earlier_shorter_state_vector_is_fed_its_features(tmp_path, capsys):
    from vtg_gym.envs.state_obs import STATE_SIZE

    env = gym.make("vtg_gym/Drive-v0", observation="state", traffic="empty")
    old = STATE_SIZE - 4
    short = gym.wrappers.TransformObservation(env, lambda o: o[:old])
    short.observation_space = gym.spaces.Box(-10.0, 10.0, (old,), np.float32)
    model = PPO("MlpPolicy", short, n_steps=8, batch_size=8, n_epochs=1, seed=0, device="cpu")
    model.save(tmp_path / "old")
    agent = SB3Agent(str(tmp_path / "old.zip"))
    agent.reset(env)
    assert f"the first {old} of the env's {STATE_SIZE} state features" in capsys.readouterr().out
    obs, info = env.reset(seed=0)
    np.testing.assert_array_equal(agent.act(obs, info), model.predict(obs[:old], deterministic=True)[0])
    wrong = gym.spaces.Box(-5.0, 5.0, (old,), np.float32)  # not a prefix of the env's: still an error
    agent.observation_space = wrong
    with pytest.raises(ValueError, match="does not fit this env"):
        agent.reset(env)
    env.close()
