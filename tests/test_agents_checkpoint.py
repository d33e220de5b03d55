import pickle

import pytest
import torch

from agents import registry
from agents.train.checkpoint import CheckpointError, load_model, read_checkpoint, save_checkpoint
from agents_helpers import single_thread, tiny_config  # noqa: F401

pytestmark = pytest.mark.usefixtures("single_thread")


def _saved(tmp_path, name="vtgnet"):
    torch.manual_seed(0)
    cfg = tiny_config(name)
    model = registry.get(name).make(cfg)
    model.image_norm.set([0.4, 0.5, 0.6], [0.2, 0.2, 0.3])
    path = save_checkpoint(tmp_path / "model.pt", name, cfg, model, {"epoch": 3, "history": [{"loss": 1.0}]})
    return path, model, cfg


@pytest.mark.parametrize("name", ["vtgnet", "m2", "cnnstate_fc", "cilrs"])
def test_round_trip(tmp_path, name):
    path, model, cfg = _saved(tmp_path, name)
    loaded, doc = load_model(path)
    assert type(loaded) is type(model) and loaded.config == cfg
    assert doc["train"]["epoch"] == 3
    theirs = loaded.state_dict()
    for k, v in model.state_dict().items():
        assert torch.equal(theirs[k], v), k
    assert torch.equal(loaded.image_norm.mean, torch.tensor([0.4, 0.5, 0.6]))  # statistics travel along
    torch.load(path, weights_only=True)  # loads without unpickling code


def test_tampered_weights_are_detected(tmp_path):
    path, _, _ = _saved(tmp_path)
    doc = torch.load(path, weights_only=True)
    key = next(k for k in doc["state_dict"] if k.endswith("fc.weight"))
    doc["state_dict"][key][0, 0] += 1.0
    torch.save(doc, path)
    with pytest.raises(CheckpointError, match="has been modified"):
        load_model(path)


def test_tampered_config_is_detected(tmp_path):
    path, _, _ = _saved(tmp_path)
    doc = torch.load(path, weights_only=True)
    doc["model"]["config"]["lstm_hidden"] = 99
    torch.save(doc, path)
    with pytest.raises(CheckpointError, match="has been modified"):
        read_checkpoint(path)


def test_truncated_file(tmp_path):
    path, _, _ = _saved(tmp_path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match="not a loadable checkpoint"):
        load_model(path)


def test_foreign_files(tmp_path):
    _, model, _ = _saved(tmp_path)
    bare = tmp_path / "bare.pt"
    torch.save(model.state_dict(), bare)
    with pytest.raises(CheckpointError, match="bare state dict"):
        load_model(bare)
    odd = tmp_path / "pickled.pt"
    with open(odd, "wb") as f:
        pickle.dump({"format": "vtg_gym.agents.checkpoint", "obj": registry.ModelSpec}, f)
    with pytest.raises(CheckpointError, match="weights_only"):
        load_model(odd)
    with pytest.raises(CheckpointError, match="no checkpoint"):
        load_model(tmp_path / "missing.pt")


def test_unknown_model_or_config_key(tmp_path):
    path, model, cfg = _saved(tmp_path)
    from agents.dataclass_cli import as_dict
    from agents.train.checkpoint import state_digest

    doc = torch.load(path, weights_only=True)
    doc["model"]["name"] = "not_a_model"
    doc["digest"] = state_digest("not_a_model", doc["model"]["config"], doc["state_dict"])
    torch.save(doc, path)
    with pytest.raises(CheckpointError, match="valid models: vtgnet"):
        load_model(path)
    doc["model"] = {"name": "vtgnet", "config": dict(as_dict(cfg), colour="red")}
    doc["digest"] = state_digest("vtgnet", doc["model"]["config"], doc["state_dict"])
    torch.save(doc, path)
    with pytest.raises(CheckpointError, match="unknown keys \\['colour'\\]"):
        load_model(path)


def test_weights_that_do_not_fit(tmp_path):
    path, _, _ = _saved(tmp_path, "vtgnet")
    from agents.train.checkpoint import state_digest

    doc = torch.load(path, weights_only=True)
    doc["model"]["name"] = "m2"  # same config class, no attention layers
    doc["digest"] = state_digest("m2", doc["model"]["config"], doc["state_dict"])
    torch.save(doc, path)
    with pytest.raises(CheckpointError, match="do not fit model 'm2'"):
        load_model(path)


class _WritesMarker:
    """A pickle payload: unpickling it calls ``pathlib.Path.touch(marker)``, i.e. runs code."""

    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        import pathlib

        return pathlib.Path.touch, (pathlib.Path(self.marker),)


def test_a_checkpoint_whose_pickle_runs_code_is_refused_and_the_code_does_not_run(tmp_path, capsys):
    marker = tmp_path / "code_ran"
    evil = tmp_path / "evil.pt"
    torch.save({"format": "vtg_gym.agents.checkpoint", "payload": _WritesMarker(marker)}, evil)
    torch.load(evil, weights_only=False)  # the payload is real: an unsafe load runs it
    assert marker.exists()
    marker.unlink()
    with pytest.raises(CheckpointError, match="weights_only"):
        load_model(evil)
    assert not marker.exists()
    from vtg_gym.benchmark.cli import main

    assert main(["--agent", "vtgnet", "--agent-kwargs", f'{{"checkpoint": "{evil}"}}', "--out",
                 str(tmp_path / "bench"), "--quiet"]) == 2
    assert "weights_only" in capsys.readouterr().err
    assert not marker.exists()


def test_average_is_the_mean_of_the_weights_and_loads_as_the_model(tmp_path, capsys):
    from agents.average import main as average_main

    paths = []
    for seed in (0, 1):
        torch.manual_seed(seed)
        cfg = tiny_config("vtgnet")
        paths.append(save_checkpoint(tmp_path / f"m{seed}.pt", "vtgnet", cfg, registry.get("vtgnet").make(cfg)))
    out = tmp_path / "avg.pt"
    assert average_main([str(out), *map(str, paths)]) == 0
    a, b = (read_checkpoint(p)["state_dict"] for p in paths)
    avg, doc = load_model(out)
    for key, t in avg.state_dict().items():
        if t.is_floating_point():
            torch.testing.assert_close(t, (a[key] + b[key]) / 2, rtol=1e-6, atol=1e-6)
    assert doc["train"]["averaged_from"] == [str(p) for p in paths]
    assert any(not torch.equal(a[k], b[k]) for k in a)  # the two really differ
    # another model, or a single checkpoint, is a clear error
    other_cfg = tiny_config("cnn_fc")
    other = save_checkpoint(tmp_path / "other.pt", "cnn_fc", other_cfg, registry.get("cnn_fc").make(other_cfg))
    capsys.readouterr()
    assert average_main([str(tmp_path / "x.pt"), str(paths[0]), str(other)]) == 2
    assert "only checkpoints of one model and config can be averaged" in capsys.readouterr().err
    assert average_main([str(tmp_path / "x.pt"), str(paths[0])]) == 2
    assert "at least two checkpoints" in capsys.readouterr().err


def test_the_model_table_lists_the_papers_models_and_takes_a_users_own():
    from agents.cilrs import CILRS, CILRSConfig
    from agents.registry import ModelSpec, UnknownModelError, _REGISTRY, get, names, register

    assert names()[:4] == ["vtgnet", "cnn_fc", "cnn_lstm", "cnnstate_fc"]
    assert {"m1", "m2", "m3", "cilrs", "cilrs_pp", "frame_planner"} <= set(names())
    with pytest.raises(UnknownModelError, match="unknown model 'nope'; valid models: vtgnet, cnn_fc"):
        get("nope")
    mine = ModelSpec("my_cilrs", "a user's model", CILRSConfig, CILRS, "control", "all")
    try:
        assert register(mine) is mine and get("my_cilrs") is mine and "my_cilrs" in names()
        with pytest.raises(ValueError, match="already registered"):
            register(mine)
    finally:
        _REGISTRY.pop("my_cilrs", None)
    with pytest.raises(TypeError, match="takes a CILRSConfig"):
        get("cilrs").make(tiny_config("vtgnet"))
