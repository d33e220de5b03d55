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
