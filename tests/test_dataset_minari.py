"""Minari export: minari.load_dataset opens what export_to_minari writes, with the same data."""

import json

import numpy as np
import pytest

from vtg_gym.dataset import create, load, write_episode
from vtg_gym.dataset.minari_export import export_to_minari, main

import minari  # noqa: E402  (the minari extra is part of .[all])
from test_dataset_store import synthetic_steps  # noqa: E402


def make_store(root, n=3):
    create(root, {"collect": {"seed": 0}})
    outcomes = ["success", "timeout", "collision"]
    for i in range(n):
        steps, final = synthetic_steps(T=5 + i, seed=i)
        steps["semantic"] = np.random.default_rng(i).integers(0, 8, (5 + i, 8, 10), dtype=np.uint8)
        attrs = {"outcome": outcomes[i % 3], "seed": 100 + i, "town": "Town01", "vehicle": "car",
                 "traffic": "empty", "weather": "clear_day"}
        write_episode(root, i, steps, attrs, final=final if i != 1 else None)


def test_export_roundtrip(tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    make_store(tmp_path / "store")
    export_to_minari(tmp_path / "store", "vtg/unit-v0", chunk_episodes=2)
    md = minari.load_dataset("vtg/unit-v0")
    store = load(tmp_path / "store")
    assert md.total_episodes == 3 and md.total_steps == sum(len(e) for e in store)
    for ep_m, ep_s in zip(md.iterate_episodes(), store):
        T = len(ep_s)
        assert ep_m.observations["image"].shape == (T + 1, 8, 10, 3)
        np.testing.assert_array_equal(ep_m.observations["image"][:T], ep_s["image"])
        final = ep_s.final["image"] if ep_s.final else ep_s["image"][-1]
        np.testing.assert_array_equal(ep_m.observations["image"][T], final)
        assert set(ep_m.observations) == {"image", "speed", "command", "odometry"}  # the env's observation
        np.testing.assert_array_equal(ep_m.infos["position"][:T], ep_s["position"])
        np.testing.assert_allclose(ep_m.observations["odometry"][0], 0.0, atol=1e-6)  # from the first pose
        np.testing.assert_array_equal(ep_m.actions, ep_s["action"])
        np.testing.assert_array_equal(ep_m.infos["expert_action"][1:], ep_s["expert_action"])
        np.testing.assert_array_equal(ep_m.infos["noise"][1:], ep_s["noise"])
        np.testing.assert_array_equal(ep_m.infos["semantic"][:T], ep_s["semantic"])  # aligned with the images
        timeout = ep_s.attrs["outcome"] == "timeout"
        assert bool(ep_m.truncations[-1]) == timeout and bool(ep_m.terminations[-1]) == (not timeout)
        assert not ep_m.terminations[:-1].any() and not ep_m.truncations[:-1].any()
    assert str(tmp_path) not in md.storage.metadata["description"]  # no machine paths
    assert "episodes: 3" in json.loads(md.storage.metadata["description"])["card"]
    with pytest.raises(ValueError, match="already exists"):
        export_to_minari(tmp_path / "store", "vtg/unit-v0")
    assert main([str(tmp_path / "store"), "--dataset-id", "vtg/unit-v0", "--overwrite",
                 "--datasets-dir", str(tmp_path / "other")]) == 0
    assert "vtg/unit-v0" in minari.list_local_datasets()


def test_existing_id_and_missing_store_are_clear_errors_before_any_work(tmp_path, monkeypatch, capsys):
    from vtg_gym.collect.cli import main as collect_main
    from vtg_gym.dataset.minari_export import check_dataset_id

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    make_store(tmp_path / "store")
    export_to_minari(tmp_path / "store", "vtg/taken-v0")
    with pytest.raises(ValueError, match="already exists"):
        check_dataset_id("vtg/taken-v0")
    check_dataset_id("vtg/taken-v0", overwrite=True)
    check_dataset_id("vtg/free-v0")
    # The collector refuses a taken id before collecting anything.
    out = tmp_path / "collected"
    assert collect_main(["--out", str(out), "--minari-id", "vtg/taken-v0", "--quiet"]) == 2
    assert "--minari-overwrite" in capsys.readouterr().err and not list(out.glob("episodes/*"))
    assert main([str(tmp_path / "nope"), "--dataset-id", "vtg/x-v0"]) == 2
    assert "no dataset at" in capsys.readouterr().err
    # An id without its version (minari's own parser raises a TypeError on it) or of another form is refused
    # before anything is written: by the collector before collecting, by the export before any folder.
    for bad_id in ("vtg/driving", "bad id!!"):
        with pytest.raises(ValueError, match="not of the form"):
            check_dataset_id(bad_id)
        assert main([str(tmp_path / "store"), "--dataset-id", bad_id]) == 2
        assert "(namespace/)name-vN" in capsys.readouterr().err
    assert collect_main(["--out", str(out), "--minari-id", "vtg/driving", "--quiet"]) == 2
    assert "not of the form" in capsys.readouterr().err and not list(out.glob("episodes/*"))
    assert sorted(p.name for p in (tmp_path / "minari").iterdir()) == ["vtg"]
    assert sorted(p.name for p in (tmp_path / "minari" / "vtg").iterdir()) == ["namespace_metadata.json", "taken-v0"]


def test_a_store_of_several_conditions_is_refused_unless_where_picks_one(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    root = tmp_path / "mixed"
    create(root, {"collect": {"seed": 0}})
    for i, vehicle in enumerate(["car", "motorcycle", "car"]):
        steps, final = synthetic_steps(T=4, seed=i)
        write_episode(root, i, steps, {"outcome": "success", "seed": i, "town": "Town01", "vehicle": vehicle,
                                       "traffic": "empty", "weather": "clear_day"}, final=final)
    with pytest.raises(ValueError, match="mixes 2 .* --where .*vehicle=car.*vehicle=motorcycle"):
        export_to_minari(root, "vtg/mixed-v0")
    assert main([str(root), "--dataset-id", "vtg/mixed-v0", "--where", "vehicle=car"]) == 0
    assert minari.load_dataset("vtg/mixed-v0").total_episodes == 2
    assert main([str(root), "--dataset-id", "vtg/m2-v0", "--where", "colour=red"]) == 2
    assert "KEY one of town, vehicle, traffic, weather" in capsys.readouterr().err


def test_what_a_minari_user_does_collect_export_load_bc_evaluate(tmp_path, monkeypatch):
    """Export a real (tiny) collection, load it with minari, train imitation BC on the expert's labels
    and drive one episode in recover_environment(eval_env=True), with no glue code."""
    from vtg_gym.collect.cli import main as collect_main
    from vtg_gym.dataset.minari_labels import bc_trainer, expert_transitions

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    store = tmp_path / "store"
    assert collect_main(["--out", str(store), "--episodes-per-weather", "2", "--weathers", "clear_day", "--traffic",
                         "empty", "--resolution", "40x48", "--route-length", "50", "70", "--workers", "1", "--quiet",
                         "--minari-id", "vtg/user-v0"]) == 0
    ds = minari.load_dataset("vtg/user-v0")
    env = ds.recover_environment()
    eval_env = ds.recover_environment(eval_env=True)
    assert env.observation_space == ds.observation_space == eval_env.observation_space
    assert env.action_space == ds.action_space == eval_env.action_space
    assert env.unwrapped.config.traffic == "empty" and eval_env.unwrapped.config.weathers[0] == "clear_day"
    assert len(eval_env.unwrapped.config.weathers) == 5 and eval_env.config.period_s == 5.0  # the benchmark task
    assert env.config.period_s == 6.0  # the collection's noise
    demos = expert_transitions(ds, actions="expert")
    applied = expert_transitions(ds, actions="applied")
    assert len(demos) == ds.total_steps and demos.dones.sum() == 2
    noisy = np.array([i["noise"] for i in demos.infos])
    assert noisy.any() and np.all(demos.acts[~noisy] == applied.acts[~noisy])
    assert not np.allclose(demos.acts[noisy, 0], applied.acts[noisy, 0])  # the label is not the noise
    with pytest.raises(ValueError, match="'expert' .* or 'applied'"):
        expert_transitions(ds, actions="noisy")
    assert demos.obs.get("image").shape[1:] == (3, 40, 48)  # SB3's CNN layout; predict turns env images around
    trainer = bc_trainer(ds, actions="expert", rng=np.random.default_rng(0), batch_size=16)
    trainer.train(n_batches=4)
    obs, info = eval_env.reset(seed=0)
    for _ in range(3000):
        action, _ = trainer.policy.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = eval_env.step(action)
        if terminated or truncated:
            break
    assert info["outcome"] in ("success", "collision", "timeout", "off_route")
    env.close()
    eval_env.close()


def test_an_interrupted_export_leaves_no_dataset_and_the_rerun_writes_it(tmp_path, monkeypatch):
    """The export is written beside the datasets directory and moved into place whole: stopped half-way
    (here by an error in its second chunk) it leaves nothing under the id, and the same command then
    exports it; a half-written folder left by an older export is named, and --overwrite replaces it."""
    import vtg_gym.dataset.minari_export as mx

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    make_store(tmp_path / "store", n=3)
    original, calls = mx.episode_buffer, []

    def failing(ep, index):
        calls.append(index)
        if len(calls) == 2:
            raise KeyboardInterrupt  # Ctrl-C after the first chunk was written
        return original(ep, index)

    monkeypatch.setattr(mx, "episode_buffer", failing)
    with pytest.raises(KeyboardInterrupt):
        export_to_minari(tmp_path / "store", "vtg/part-v0", chunk_episodes=1)
    monkeypatch.setattr(mx, "episode_buffer", original)
    assert not (tmp_path / "minari" / "vtg" / "part-v0").exists() and "vtg/part-v0" not in minari.list_local_datasets()
    assert export_to_minari(tmp_path / "store", "vtg/part-v0", chunk_episodes=1).total_episodes == 3
    assert not list((tmp_path / "minari").glob(".partial-*"))  # the staging directory is gone
    # A folder that is no whole dataset (what an interrupted export of an earlier version left)
    broken = tmp_path / "minari" / "vtg" / "old-v0"
    (broken / "data").mkdir(parents=True)
    with pytest.raises(ValueError, match="no whole dataset"):
        export_to_minari(tmp_path / "store", "vtg/old-v0")
    assert export_to_minari(tmp_path / "store", "vtg/old-v0", overwrite=True).total_episodes == 3
