"""agents.rl.train_sb3: a tiny PPO run on the state observation, resumed, then driven by --agent sb3."""

import json

import pytest

from agents.rl.train_sb3 import RLConfig, main, train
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
    with pytest.raises(FileNotFoundError, match="no .*last.zip"):
        train(RLConfig(out="/nonexistent_dir_for_test/x", resume=True, n_envs=1))


def test_bench_rl_prints_its_ratios(capsys):
    import re

    from experiments.bench_rl import main as bench

    bench(["--steps", "20"])
    lines = capsys.readouterr().out.strip().splitlines()
    assert re.fullmatch(r"state vs camera: \d+\.\d\dx", lines[2])
    assert re.fullmatch(r"SubprocVecEnv 2 vs 1: \d+\.\d\dx", lines[-1])
