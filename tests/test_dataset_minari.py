"""Minari export: minari.load_dataset opens what export_to_minari writes, with the same data."""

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
        write_episode(root, i, steps, {"outcome": outcomes[i % 3], "seed": 100 + i, "town": "Town01"},
                      final=final if i != 1 else None)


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
        np.testing.assert_array_equal(ep_m.actions, ep_s["action"])
        np.testing.assert_array_equal(ep_m.infos["expert_action"][1:], ep_s["expert_action"])
        np.testing.assert_array_equal(ep_m.infos["noise"][1:], ep_s["noise"])
        timeout = ep_s.attrs["outcome"] == "timeout"
        assert bool(ep_m.truncations[-1]) == timeout and bool(ep_m.terminations[-1]) == (not timeout)
        assert not ep_m.terminations[:-1].any() and not ep_m.truncations[:-1].any()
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
