"""agents.rl.train_sb3: a tiny PPO run on the state observation, resumed, then driven by --agent sb3."""

import json

import numpy as np
import pytest

from agents.rl.train_sb3 import RLConfig, main, make_env, train
from camera_helpers import drives_a_camera_env
from vtg_gym.sb3_agent import SB3Agent


def test_train_resume_and_load(tmp_path, capsys):
    out = tmp_path / "ppo"
    args = ["--out", str(out), "--n-envs", "1", "--checkpoint-every", "32", "--algo-kwargs",
            json.dumps({"n_steps": 32, "batch_size": 32, "n_epochs": 1})]
    main(args + ["--timesteps", "64"])
    assert (out / "model.zip").exists() and (out / "last.zip").exists() and any((out / "tb").rglob("events*"))
    main(args + ["--timesteps", "128", "--resume"])
    assert "128 steps" in capsys.readouterr().out
    agent = SB3Agent(str(out / "model.zip"))
    assert agent.algo == "ppo" and agent.env_options == {"observation": "state"}
    assert json.loads((out / "config.json").read_text())["timesteps"] == 128


def test_bad_options_are_clear():
    with pytest.raises(ValueError, match="valid: ppo"):
        RLConfig(out="x", algo="dqn")
    with pytest.raises(ValueError, match="--algo-kwargs is not JSON"):
        RLConfig(out="x", algo_kwargs="{n_steps")
    with pytest.raises(ValueError, match=r"--reward: unknown key\(s\) \['colision'\]; valid keys are .*'collision'"):
        RLConfig(out="x", reward='{"colision": 200}')
    with pytest.raises(ValueError, match="--reward must be a JSON object"):
        RLConfig(out="x", reward="[200]")
    with pytest.raises(FileNotFoundError, match="no .*last.zip"):
        train(RLConfig(out="/nonexistent_dir_for_test/x", resume=True, n_envs=1))


def test_bench_rl_prints_its_ratios(capsys):
    import re

    from experiments.bench_rl import main as bench

    bench(["--steps", "20"])
    lines = capsys.readouterr().out.strip().splitlines()
    assert re.fullmatch(r"state vs camera: \d+\.\d\dx", lines[2])
    assert re.fullmatch(r"SubprocVecEnv 2 vs 1: \d+\.\d\dx", lines[-3])
    assert re.fullmatch(r"privileged_info on vs off: \d+\.\d\dx", lines[-1])


def test_rl_table_benchmarks_a_row_and_reports_its_training_cost(tmp_path):
    from experiments.rl_table import main as rl_table

    run = tmp_path / "ppo"
    main(["--out", str(run), "--n-envs", "1", "--timesteps", "64", "--algo-kwargs",
          json.dumps({"n_steps": 32, "batch_size": 32, "n_epochs": 1})])
    out = tmp_path / "table"
    assert rl_table(["--row", f"tiny_ppo={run / 'model.zip'}", "--tasks", "TrainingConditions-Empty",
                     "--episodes-per-task", "1", "--workers", "1", "--runs", str(tmp_path / "runs"),
                     "--out", str(out), "--quiet"]) == 0
    text = (out / "table.md").read_text()
    row = next(line for line in text.splitlines() if line.startswith("| tiny_ppo | sb3 ppo on TrainingConditions-Empty"))
    assert row.split("|")[3].strip() == "64"  # env steps, from the run's TensorBoard log
    assert not (out / "learning_curves.png").exists()  # 64 steps: no episode ended, no return logged yet
    from torch.utils.tensorboard import SummaryWriter

    from experiments.rl_table import plot_curves

    with SummaryWriter(str(run / "tb" / "more")) as w:
        for step, value in ((64, -10.0), (128, 5.0)):
            w.add_scalar("rollout/ep_rew_mean", value, step)
    assert plot_curves({"tiny_ppo": run / "model.zip"}, tmp_path / "curves.png")
    assert (tmp_path / "curves.png").stat().st_size > 1000
    assert json.loads((out / "tiny_ppo" / "results.json").read_text())["TrainingConditions-Empty"]["episodes"] == 1
    assert rl_table(["--row", "x=/nonexistent/model.zip"]) == 2

    # --keep: a later invocation with another row keeps tiny_ppo's row from OUT, though its model is gone.
    (run / "model.zip").rename(tmp_path / "other.zip")
    common = ["--tasks", "TrainingConditions-Empty", "--episodes-per-task", "1", "--workers", "1",
              "--runs", str(tmp_path / "runs"), "--out", str(out), "--quiet"]
    assert rl_table(["--row", f"second={tmp_path / 'other.zip'}", "--keep"] + common) == 0
    labels = [line.split("|")[1].strip() for line in (out / "table.md").read_text().splitlines()
              if line.startswith("| ") and "TrainingConditions-Empty" in line and "sb3" not in line]
    assert labels[:2] == ["tiny_ppo", "second"]
    assert "| tiny_ppo | sb3 ppo on TrainingConditions-Empty | 64 |" in (out / "table.md").read_text()
    assert rl_table(["--row", f"third={tmp_path / 'other.zip'}", "--keep"] + common[:3] + ["2"] + common[4:]) == 2


def test_init_from_loads_a_model_or_a_policy_file_and_refuses_a_network_that_does_not_fit(tmp_path):
    import gymnasium as gym
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.policies import ActorCriticPolicy

    import vtg_gym  # noqa: F401
    from agents.rl.train_sb3 import init_weights

    env = gym.make("vtg_gym/Drive-v0", observation="state")
    source = ActorCriticPolicy(env.observation_space, env.action_space, lambda _: 1e-3, net_arch=[16, 16])
    policy_file = tmp_path / "bc_policy.pt"
    source.save(str(policy_file))  # how imitation's bc.policy.save writes it
    model = PPO("MlpPolicy", env, policy_kwargs={"net_arch": [16, 16]}, n_steps=32, seed=1)
    init_weights(model, policy_file)
    for k, v in source.state_dict().items():
        torch.testing.assert_close(model.policy.state_dict()[k], v)
    model.save(tmp_path / "ppo.zip")
    other = PPO("MlpPolicy", env, policy_kwargs={"net_arch": [16, 16]}, n_steps=32, seed=2)
    init_weights(other, tmp_path / "ppo.zip")
    torch.testing.assert_close(other.policy.state_dict()["action_net.weight"], source.state_dict()["action_net.weight"])
    wider = PPO("MlpPolicy", env, policy_kwargs={"net_arch": [32, 32]}, n_steps=32)
    with pytest.raises(ValueError, match="does not fit"):
        init_weights(wider, policy_file)
    with pytest.raises(ValueError, match="--init-from: no file"):
        RLConfig(out="x", init_from=str(tmp_path / "missing.zip"))
    env.close()


def test_init_from_a_shorter_state_vector_widens_the_first_layers_and_acts_the_same(tmp_path):
    """A model trained before features were appended to ``state`` starts a new run acting exactly as it
    did: the new inputs get zero weights."""
    import gymnasium as gym
    import torch
    from stable_baselines3 import PPO

    import vtg_gym  # noqa: F401
    from agents.rl.train_sb3 import init_weights
    from vtg_gym.envs.state_obs import STATE_SIZE

    env = gym.make("vtg_gym/Drive-v0", observation="state")
    old = 18
    short_env = gym.wrappers.TransformObservation(env, lambda o: o[:old])
    short_env.observation_space = gym.spaces.Box(-10.0, 10.0, (old,), np.float32)
    source = PPO("MlpPolicy", short_env, policy_kwargs={"net_arch": [16, 16]}, n_steps=32, seed=1)
    source.save(tmp_path / "old.zip")
    model = PPO("MlpPolicy", env, policy_kwargs={"net_arch": [16, 16]}, n_steps=32, seed=2)
    init_weights(model, tmp_path / "old.zip")
    first = model.policy.state_dict()["mlp_extractor.policy_net.0.weight"]
    assert first.shape == (16, STATE_SIZE) and torch.all(first[:, old:] == 0)
    obs = np.random.default_rng(0).uniform(-1, 1, (5, STATE_SIZE)).astype(np.float32)
    with torch.no_grad():
        a_new = model.policy.get_distribution(torch.as_tensor(obs)).distribution.mean
        a_old = source.policy.get_distribution(torch.as_tensor(obs[:, :old])).distribution.mean
        v_new, v_old = model.policy.predict_values(torch.as_tensor(obs)), source.policy.predict_values(
            torch.as_tensor(obs[:, :old]))
    torch.testing.assert_close(a_new, a_old)
    torch.testing.assert_close(v_new, v_old)
    env.close()


def test_reward_weights_shape_the_training_env_only():
    """--reward replaces the training env's reward weights; the saved model's env options (what the
    benchmark builds its env with) stay the observation's alone."""
    dense_off = json.dumps({"progress_per_m": 0, "lane_offset_per_m": 0, "heading_per_rad": 0, "overspeed_per_m_s": 0})
    cfg = RLConfig(out="x", n_envs=1, reward=dense_off)
    assert cfg.env_options() == {"observation": "state"}
    rewards = {}
    for name, c in (("default", RLConfig(out="x", n_envs=1)), ("off", cfg)):
        env = make_env(c, 0)()
        rewards[name] = [env.step(np.array([0.0, 0.6, 0.0], np.float32))[1] for _ in range(30)]
        env.close()
    assert sum(rewards["default"]) > 0.5  # metres of progress
    assert rewards["off"] == [0.0] * 30


def test_critic_warmup_holds_the_actor_and_trains_the_value_function(tmp_path, capsys):
    import gymnasium as gym
    import torch
    from stable_baselines3.common.policies import ActorCriticPolicy

    import vtg_gym  # noqa: F401
    from agents.rl.train_sb3 import actor_parameters
    from vtg_gym.wrappers.steer_accel import SteerAccel

    env = SteerAccel(gym.make("vtg_gym/Drive-v0", observation="state"))
    source = ActorCriticPolicy(env.observation_space, env.action_space, lambda _: 1e-3, net_arch=[16, 16])
    source.save(str(tmp_path / "bc.pt"))
    env.close()
    kwargs = json.dumps({"n_steps": 32, "batch_size": 32, "n_epochs": 2, "policy_kwargs": {"net_arch": [16, 16]}})
    args = ["--n-envs", "1", "--action", "accel", "--init-from", str(tmp_path / "bc.pt"), "--algo-kwargs", kwargs]
    train(RLConfig(**{"out": str(tmp_path / "warm"), "timesteps": 64, "n_envs": 1, "action": "accel",
                      "init_from": str(tmp_path / "bc.pt"), "algo_kwargs": kwargs, "critic_warmup": 64}),
          progress=False)
    warm = SB3Agent(str(tmp_path / "warm" / "model.zip")).policy.state_dict()
    src = source.state_dict()
    actor = {n for n, p in source.named_parameters() if any(p is q for q in actor_parameters(source))}
    assert actor and "value_net.weight" not in actor and "log_std" in actor
    for name in actor:  # held through both updates
        torch.testing.assert_close(warm[name], src[name])
    assert not torch.equal(warm["value_net.weight"], src["value_net.weight"])  # the critic learned
    main(["--out", str(tmp_path / "after"), "--timesteps", "96", "--critic-warmup", "32"] + args)
    assert "critic warm-up over at 64 steps" in capsys.readouterr().out
    after = SB3Agent(str(tmp_path / "after" / "model.zip")).policy.state_dict()
    assert not torch.equal(after["action_net.weight"], src["action_net.weight"])  # then the actor trains
    with pytest.raises(ValueError, match="ppo, a2c"):
        RLConfig(out="x", algo="sac", critic_warmup=10)


def test_flat_camera_ppo_starts_from_a_camera_bc_policy_and_drives_the_camera_env(tmp_path, capsys):
    """--flat-camera trains on the FlatCamera vector through FlatCameraExtractor: a camera BC policy
    (train_imitation --observation camera builds this network) loads with --init-from, the actor is held
    through the critic warm-up, and --agent sb3 renders the policy's camera and flattens it."""
    import gymnasium as gym
    import torch
    from stable_baselines3.common.policies import ActorCriticPolicy

    import vtg_gym  # noqa: F401
    from agents.rl.flat_camera import FlatCameraExtractor
    from agents.rl.train_sb3 import actor_parameters
    from vtg_gym.wrappers.flat_camera import FlatCamera
    from vtg_gym.wrappers.steer_accel import SteerAccel

    h, w = 36, 48
    env = FlatCamera(SteerAccel(gym.make("vtg_gym/Drive-v0", observation="camera", camera={"height": h, "width": w})))
    source = ActorCriticPolicy(env.observation_space, env.action_space, lambda _: 1e-3, net_arch=[16, 16],
                               features_extractor_class=FlatCameraExtractor,
                               features_extractor_kwargs=dict(height=h, width=w))
    source.save(str(tmp_path / "bc.pt"))
    env.close()
    kwargs = json.dumps({"n_steps": 32, "batch_size": 32, "n_epochs": 1, "policy_kwargs": {"net_arch": [16, 16]}})
    main(["--out", str(tmp_path / "ppo"), "--n-envs", "1", "--action", "accel", "--observation", "camera",
          "--flat-camera", "--camera-height", str(h), "--camera-width", str(w), "--timesteps", "32",
          "--critic-warmup", "32", "--init-from", str(tmp_path / "bc.pt"), "--algo-kwargs", kwargs])
    assert "(camera, flat): 32 steps" in capsys.readouterr().out
    agent = SB3Agent(str(tmp_path / "ppo" / "model.zip"))
    src, got = source.state_dict(), agent.policy.state_dict()
    actor = {n for n, p in source.named_parameters() if any(p is q for q in actor_parameters(source))}
    assert any(n.startswith("features_extractor.cnn") for n in actor)
    for name in actor:  # the BC policy's CNN and actor came over and were held
        torch.testing.assert_close(got[name], src[name])
    drives_a_camera_env(tmp_path / "ppo" / "model.zip", h, w)


def test_flat_camera_options_are_checked():
    with pytest.raises(ValueError, match="needs --observation camera, not 'state'"):
        RLConfig(out="x", flat_camera=True)
    with pytest.raises(ValueError, match="at least 36 px"):
        RLConfig(out="x", observation="camera", flat_camera=True, camera_height=20, camera_width=48)
    with pytest.raises(ValueError, match=r"sets policy_kwargs \['features_extractor_class'\] itself"):
        RLConfig(out="x", observation="camera", flat_camera=True,
                 algo_kwargs='{"policy_kwargs": {"features_extractor_class": null}}')


def test_training_cost_names_a_camera_observation_and_leaves_state_rows_as_they_were(tmp_path):
    from torch.utils.tensorboard import SummaryWriter

    from experiments.rl_table import training_cost

    bc = tmp_path / "bc_camera"
    bc.mkdir()
    (bc / "result.json").write_text(json.dumps({
        "expert_labels": 100, "method": "bc", "task": "TrainingConditions-Dynamic", "action": "accel",
        "wall_s": 10.0, "env_options": {"observation": "camera", "camera": {"height": 44, "width": 100}}}))
    assert training_cost(bc / "policy.pt")["trainer"] == \
        "imitation bc on TrainingConditions-Dynamic, steer/accel action, camera 44x100 observation"
    (bc / "result.json").write_text(json.dumps({"expert_labels": 100, "method": "dagger", "wall_s": 10.0}))
    assert training_cost(bc / "policy.pt")["trainer"] == "imitation dagger"  # an older state run: no options

    ppo = tmp_path / "ppo_camera"
    with SummaryWriter(str(ppo / "tb" / "ppo_0")) as w:
        w.add_scalar("time/fps", 60.0, 2048)
    for observation, note in (("camera", ", camera 44x100 observation"), ("state", "")):
        (ppo / "config.json").write_text(json.dumps({"algo": "ppo", "task": "TrainingConditions-Empty",
                                                     "observation": observation, "camera_height": 44,
                                                     "camera_width": 100}))
        cost = training_cost(ppo / "model.zip")
        assert cost["trainer"] == "sb3 ppo on TrainingConditions-Empty" + note
        assert cost["env_steps"] == 2048
