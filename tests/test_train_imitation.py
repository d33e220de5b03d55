"""agents.rl.train_imitation: imitation's BC and DAgger with the expert labelling from info under a
SubprocVecEnv; the labels are the expert's un-noised actions; runs resume; the policy drives
through --agent sb3."""

import json

import numpy as np
import pytest

import agents.rl.train_imitation as ti
from camera_helpers import drives_a_camera_env as _drives_a_camera_env
from vtg_gym.sb3_agent import SB3Agent


@pytest.fixture
def short_routes(monkeypatch):
    """Short routes (60-100 m), so that a few hundred steps are several whole episodes."""
    monkeypatch.setattr(ti, "BASE_ENV_OPTIONS", {"route_length_m": (60.0, 100.0)})


def _demos(path):
    from imitation.data import serialize

    return [t for p in sorted(path.glob("*.npz")) for t in serialize.load(p)]


@pytest.mark.slow
def test_dagger_labels_are_the_experts_unnoised_actions_and_a_run_resumes(tmp_path, short_routes, capsys):
    out = tmp_path / "dagger"
    args = ["--out", str(out), "--method", "dagger", "--expert-steps", "400", "--rounds", "2", "--epochs", "1",
            "--n-envs", "2"]
    ti.main(args)
    result = json.loads((out / "result.json").read_text())
    assert result["method"] == "dagger" and len(result["labels_per_round"]) == 2
    assert min(result["labels_per_round"]) >= 200 and result["expert_labels"] == sum(result["labels_per_round"])

    # Round 0: the expert drives (beta 1); every label is what it intended, and while AddNoise perturbs
    # the steering the label is not what was applied.
    round0 = _demos(out / "dagger" / "demos" / "round-000")
    acts = np.concatenate([t.acts for t in round0])
    intended = np.stack([i["action_intended"] for t in round0 for i in t.infos])
    applied = np.stack([i["action_applied"] for t in round0 for i in t.infos])
    noisy = np.array([i["noise_active"] for t in round0 for i in t.infos])
    np.testing.assert_array_equal(acts, intended)
    assert noisy.sum() > 5 and np.all(np.abs(applied[noisy, 0] - acts[noisy, 0]) > 1e-4)
    np.testing.assert_array_equal(applied[~noisy], acts[~noisy])
    assert "privileged" not in round0[0].infos[0], "LatestInfos keeps the expert's inputs out of saved demos"
    # Round 1: the learner drives (beta 0), the expert still labels: labels differ from what was driven.
    round1 = _demos(out / "dagger" / "demos" / "round-001")
    acts1 = np.concatenate([t.acts for t in round1])
    intended1 = np.stack([i["action_intended"] for t in round1 for i in t.infos])
    assert np.mean(np.any(np.abs(acts1 - intended1) > 1e-3, axis=1)) > 0.5

    # Resume with one more round: rounds 0 and 1 stay as they are, round 2 is added.
    before = sorted(p.name for p in (out / "dagger" / "demos").rglob("*.npz"))
    ti.main(args[:args.index("--rounds")] + ["--rounds", "3", "--epochs", "1", "--n-envs", "2", "--resume"])
    assert "resumed at round 2" in capsys.readouterr().out
    after = sorted(p.name for p in (out / "dagger" / "demos").rglob("*.npz"))
    assert set(before) < set(after) and len(json.loads((out / "result.json").read_text())["labels_per_round"]) == 3

    agent = SB3Agent(str(out / "policy.pt"))
    assert agent.env_options["observation"] == "state"


def test_bc_reuses_its_demonstrations_on_resume_and_refuses_a_used_out(tmp_path, short_routes):
    out = tmp_path / "bc"
    args = ["--out", str(out), "--method", "bc", "--expert-steps", "200", "--epochs", "1", "--n-envs", "1"]
    ti.main(args)
    result = json.loads((out / "result.json").read_text())
    assert result["expert_labels"] >= 200 and result["successes"] == result["episodes"]
    demos = sorted(p.stat().st_mtime_ns for p in (out / "demos").rglob("*"))
    with pytest.raises(FileExistsError, match="--resume"):
        ti.main(args)
    ti.main(args + ["--resume"])
    assert sorted(p.stat().st_mtime_ns for p in (out / "demos").rglob("*")) == demos
    assert json.loads((out / "result.json").read_text())["expert_labels"] == result["expert_labels"]


def _camera_demos_check(trajs, layout, expert_drove=True):
    """The flat camera observations hold the rendered image; every label is the expert's intended action
    where it drove, and mostly differs from what the learner drove where it did not."""
    obs = np.concatenate([t.obs for t in trajs])
    assert obs.shape[1:] == (layout.size,) and np.issubdtype(obs.dtype, np.floating)  # imitation reads back float64
    image = obs[:, layout.image].reshape(-1, layout.height, layout.width, 3)
    assert image.std() > 1 and image.min() >= 0 and image.max() <= 255, "the camera was rendered"
    assert np.all(obs[:, layout.command].sum(axis=1) == 1), "the command is one-hot"
    assert len(trajs[0].obs) == len(trajs[0].acts) + 1
    intended = np.stack([i["action_intended"] for t in trajs for i in t.infos])
    labels = np.concatenate([t.acts for t in trajs])
    if expert_drove:
        np.testing.assert_array_equal(labels, intended)
    else:
        assert np.mean(np.any(np.abs(labels - intended) > 1e-3, axis=1)) > 0.5


def test_camera_bc_learns_from_the_flat_image_speed_and_command_with_the_experts_labels(tmp_path, short_routes):
    from vtg_gym.wrappers.flat_camera import FlatCameraLayout

    out = tmp_path / "bc_camera"
    args = ["--out", str(out), "--method", "bc", "--observation", "camera", "--camera-height", "44",
            "--camera-width", "100", "--expert-steps", "150", "--epochs", "1", "--batch-size", "64", "--n-envs", "1"]
    ti.main(args)
    result = json.loads((out / "result.json").read_text())
    files = sorted((p.name, p.stat().st_mtime_ns) for p in (out / "demos").rglob("*"))
    ti.main(args + ["--resume"])
    assert sorted((p.name, p.stat().st_mtime_ns) for p in (out / "demos").rglob("*")) == files
    assert json.loads((out / "result.json").read_text())["expert_labels"] == result["expert_labels"]
    assert result["env_options"] == {"route_length_m": [60.0, 100.0], "observation": "camera",
                                     "camera": {"height": 44, "width": 100}}
    from agents.rl import demos

    _camera_demos_check(demos.load(out / "demos"), FlatCameraLayout(44, 100))
    _drives_a_camera_env(out / "policy.pt", 44, 100)


@pytest.mark.slow
def test_camera_dagger_trains_on_the_flat_camera_vector(tmp_path, short_routes):
    from vtg_gym.wrappers.flat_camera import FlatCameraLayout

    out = tmp_path / "dagger_camera"
    ti.main(["--out", str(out), "--method", "dagger", "--observation", "camera", "--camera-height", "36",
             "--camera-width", "48", "--expert-steps", "240", "--rounds", "2", "--epochs", "1", "--batch-size", "64",
             "--n-envs", "1"])
    result = json.loads((out / "result.json").read_text())
    assert len(result["labels_per_round"]) == 2 and min(result["labels_per_round"]) >= 120
    layout = FlatCameraLayout(36, 48)
    for r in (0, 1):  # round 1 is driven by the learner; the expert labels both
        _camera_demos_check(_demos(out / "dagger" / "demos" / f"round-00{r}"), layout, expert_drove=r == 0)
    _drives_a_camera_env(out / "policy.pt", 36, 48)


def test_bad_options_are_clear():
    with pytest.raises(ValueError, match="--rounds must be >= 1"):
        ti.ILConfig(out="x", rounds=0)
    with pytest.raises(ValueError, match=">= 36"):
        ti.ILConfig(out="x", method="bc", observation="camera", camera_height=24)
    with pytest.raises(ValueError, match="valid: TrainingConditions-Empty"):
        ti.ILConfig(out="x", task="Nowhere")
    with pytest.raises(ValueError, match="at least --rounds"):
        ti.ILConfig(out="x", expert_steps=3, rounds=5)


def test_learner_deterministic_drives_by_the_policys_mean(tmp_path):
    import gymnasium as gym
    from imitation.algorithms import dagger
    from stable_baselines3.common.vec_env import DummyVecEnv

    import vtg_gym  # noqa: F401

    venv = DummyVecEnv([lambda: gym.make("vtg_gym/Drive-v0", observation="state", traffic="empty")])
    cfg = ti.ILConfig(out=str(tmp_path), n_envs=1)
    trainer = dagger.DAggerTrainer(venv=venv, scratch_dir=tmp_path / "s", rng=np.random.default_rng(0),
                                   bc_trainer=ti.bc_trainer(cfg, venv, tmp_path))
    trainer.beta_schedule = lambda _: 0.0  # the learner drives every step
    obs = np.repeat(venv.reset(), 8, axis=0)
    mean = trainer.policy.predict(obs, deterministic=True)[0]
    sure = ti.trajectory_collector(trainer, deterministic=True).get_robot_acts
    np.testing.assert_array_equal(sure(obs), mean)
    sampled = ti.trajectory_collector(trainer, deterministic=False).get_robot_acts(obs)  # imitation's default
    assert np.abs(sampled - mean).max() > 1e-3
    venv.close()


def test_dagger_keeps_its_demonstrations_at_the_observation_dtype(tmp_path):
    """imitation reads saved rounds back as float64 (twice the memory of the float32 camera vector);
    our trainer casts them back, values unchanged."""
    import gymnasium as gym
    from imitation.data import serialize, types
    from stable_baselines3.common.vec_env import DummyVecEnv

    import vtg_gym  # noqa: F401
    from agents.rl.dagger_demos import SpaceDtypeDAggerTrainer

    venv = DummyVecEnv([lambda: gym.make("vtg_gym/Drive-v0", observation="state", traffic="empty",
                                         camera_enabled=False)])
    cfg = ti.ILConfig(out=str(tmp_path), n_envs=1)
    trainer = SpaceDtypeDAggerTrainer(venv=venv, scratch_dir=tmp_path / "s", rng=np.random.default_rng(0),
                                      bc_trainer=ti.bc_trainer(cfg, venv, tmp_path))
    rng = np.random.default_rng(1)
    obs = rng.normal(size=(6,) + venv.observation_space.shape).astype(np.float32)
    acts = rng.uniform(-1, 1, size=(5,) + venv.action_space.shape).astype(np.float32)
    round_dir = trainer._demo_dir_path_for_round(0)
    serialize.save(round_dir / "dagger-demo-0.npz", [types.Trajectory(obs=obs, acts=acts, infos=None, terminal=True)])
    assert serialize.load(round_dir / "dagger-demo-0.npz")[0].obs.dtype == np.float64  # imitation's own reading
    transitions, counts = trainer._load_all_demos()
    assert counts == [1] and transitions.obs.dtype == np.float32 and transitions.next_obs.dtype == np.float32
    np.testing.assert_array_equal(transitions.obs, obs[:-1])
    np.testing.assert_array_equal(transitions.acts, acts)
    venv.close()


def test_saved_demonstrations_load_back_at_the_given_dtype(tmp_path):
    """BC's --resume reads its demonstrations at the observation dtype too (imitation gives float64)."""
    from imitation.data import types

    from agents.rl import demos

    obs = np.arange(12, dtype=np.float32).reshape(4, 3) / 7
    demos.save(tmp_path / "d", [types.Trajectory(obs=obs, acts=np.zeros((3, 2), np.float32), infos=None, terminal=True)])
    assert demos.load(tmp_path / "d")[0].obs.dtype == np.float64
    (back,) = demos.load(tmp_path / "d", np.float32)
    assert back.obs.dtype == np.float32
    np.testing.assert_array_equal(back.obs, obs)
