"""The episode store: atomic writes, the terminal observation, attributes, clear errors."""

import numpy as np
import pytest

from vtg_gym.dataset import (STEP_FIELDS, DatasetError, create, episode_path, load, read_attrs,
                             remove_stale_temporaries, write_episode)


def synthetic_steps(T=7, h=8, w=10, seed=0):
    rng = np.random.default_rng(seed)
    steps = {}
    for name, f in STEP_FIELDS.items():
        shape = (T,) + tuple(h if i == 0 and d == -1 else (w if d == -1 else d) for i, d in enumerate(f.shape))
        if f.dtype == "uint8":
            steps[name] = rng.integers(0, 255, shape).astype(np.uint8)
        elif f.dtype == "bool":
            steps[name] = rng.random(shape) < 0.3
        elif f.dtype.startswith("int"):
            steps[name] = rng.integers(0, 3, shape).astype(f.dtype)
        else:
            steps[name] = rng.normal(size=shape).astype(f.dtype)
    final = {"image": steps["image"][-1] // 2, "position": np.ones(3), "yaw": 0.5, "speed": np.float32(3.0),
             "command": 2}
    return steps, final


def test_roundtrip_with_final_observation(tmp_path):
    create(tmp_path, {"note": "test"})
    steps, final = synthetic_steps()
    write_episode(tmp_path, 3, steps, {"outcome": "success", "weather": "clear_day"}, final=final)
    write_episode(tmp_path, 1, *synthetic_steps(T=4)[:1], {"outcome": "timeout"})
    ds = load(tmp_path)
    assert len(ds) == 2 and ds.episode_ids == [1, 3] and ds.meta == {"note": "test"}
    ep = ds[1]
    assert len(ep) == 7 and ep.attrs["episode_id"] == 3 and ep.attrs["outcome"] == "success"
    for name in STEP_FIELDS:
        np.testing.assert_array_equal(ep[name], steps[name].astype(STEP_FIELDS[name].dtype))
    np.testing.assert_array_equal(ep.final["image"], final["image"])
    assert ds[0].final == {} and len(ds[-1]) == 7
    assert read_attrs(tmp_path, 3)["weather"] == "clear_day"


def test_clear_errors(tmp_path):
    with pytest.raises(DatasetError, match="does not exist"):
        load(tmp_path / "nope")
    (tmp_path / "a_file").write_text("")
    with pytest.raises(DatasetError, match="it is a file, not a dataset directory"):
        load(tmp_path / "a_file")
    (tmp_path / "x").mkdir()
    with pytest.raises(DatasetError, match="dataset.json"):
        load(tmp_path / "x")
    create(tmp_path)
    steps, _ = synthetic_steps()
    write_episode(tmp_path, 0, steps, {})
    ds = load(tmp_path)
    with pytest.raises(IndexError, match="out of range"):
        ds[5]
    with pytest.raises(KeyError, match="fields are"):
        ds[0]["imagee"]
    bad = dict(steps)
    bad.pop("noise")
    with pytest.raises(ValueError, match="missing"):
        write_episode(tmp_path, 1, bad, {})
    with pytest.raises(ValueError, match="final observation field"):
        write_episode(tmp_path, 1, steps, {}, final={"reward": 1.0})
    episode_path(tmp_path, 2).write_bytes(b"PK\x03\x04 truncated")
    with pytest.raises(DatasetError, match="corrupted"):
        load(tmp_path)[1]


def test_temporaries_are_invisible_and_removable(tmp_path):
    create(tmp_path)
    write_episode(tmp_path, 0, synthetic_steps()[0], {})
    tmp = episode_path(tmp_path, 1).with_name(".ep_000001.npz.12345.tmp")
    tmp.write_bytes(b"half an episode")
    assert load(tmp_path).episode_ids == [0]
    assert remove_stale_temporaries(tmp_path) == 1 and not tmp.exists()


def test_atomic_open_replaces_a_file_whole_or_not_at_all(tmp_path):
    """Every file the suite writes for resuming (episodes, results, checkpoints, caches) goes through
    atomic_open: an error mid-write leaves the old file and no temporary beside it."""
    from vtg_gym.atomic import atomic_open

    path = tmp_path / "results.json"
    path.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_open(path, "w") as f:
            f.write("half of the new")
            raise RuntimeError("interrupted")
    assert path.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["results.json"]
    with atomic_open(path, "w") as f:
        f.write("new")
    assert path.read_text() == "new" and sorted(p.name for p in tmp_path.iterdir()) == ["results.json"]
    with pytest.raises(ValueError, match="mode must start with 'w'"):
        with atomic_open(path, "a"):
            pass
