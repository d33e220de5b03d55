"""DAgger collection: another agent drives, the expert labels every state it reaches (its un-noised
action and its plan), and takes the wheel while the agent strays from its lane."""

import json

import numpy as np
import pytest
import torch

from agents.registry import get as get_model
from agents.train.checkpoint import save_checkpoint
from agents_helpers import scratch_dir, tiny_config
from vtg_gym.collect.cli import main
from vtg_gym.collect.plan import CollectConfig
from vtg_gym.collect.run import collect
from vtg_gym.dataset import load

SMALL = dict(towns=("Town01",), vehicles=("car",), traffic=("empty",), weathers=("clear_day",),
             episodes_per_weather=2, resolution=(32, 48), route_length_m=(100.0, 150.0))


class Drifter:
    """A learner that drives off: throttle on, and a slight left steer that takes it off its lane."""

    needs_camera = True

    def __init__(self, steer: float = 0.06):
        self.steer = steer

    def reset(self, env):
        pass

    def act(self, obs, info):
        return np.array([self.steer, 0.5 if obs["speed"][0] < 8 else 0.0, 0.0], np.float32)


@pytest.fixture(scope="module")
def learner():
    """An untrained VTGNet checkpoint (it stands still: nothing told it to move)."""
    torch.manual_seed(0)
    cfg = tiny_config("vtgnet")
    return str(save_checkpoint(scratch_dir("dagger") / "best.pt", "vtgnet", cfg, get_model("vtgnet").make(cfg)))


def test_the_learner_drives_and_the_expert_labels_and_takes_over(tmp_path):
    cfg = CollectConfig(**SMALL, agent="test_collect_dagger:Drifter", takeover_offset_m=1.0)
    assert cfg.dagger
    collect(tmp_path, cfg, workers=1, progress=False)
    ds = load(tmp_path)
    assert len(ds) == 2
    for ep in ds:
        d = ep["driver"]
        assert ep.attrs["labeller"] == "expert" and ep.attrs["agent_steps"] == int(d.sum()) > 0
        assert ep.attrs["outcome"] == "success"                          # the expert's takeovers save it
        assert d[0] == 1                                                 # the learner starts
        assert np.any((d[:-1] == 1) & (d[1:] == 0))                       # the expert took over...
        off = np.abs(ep["lane_offset"])
        handover = np.flatnonzero((d[:-1] == 1) & (d[1:] == 0))
        assert np.all(off[handover + 1] > 1.0)                             # ...once the learner strayed
        assert ep["expert_plan"].shape == (len(ep), 22, 3)
        # where the learner drove without noise, the applied action is the learner's, not the label
        mine = (d == 1) & ~ep["noise"]
        np.testing.assert_allclose(ep["action"][mine, 0], 0.06, atol=1e-6)
        assert np.any(np.abs(ep["action"][mine] - ep["expert_action"][mine]).max(axis=1) > 0.05)
        # where the expert drove without noise, the applied action is the label
        his = (d == 0) & ~ep["noise"]
        np.testing.assert_allclose(ep["action"][his], ep["expert_action"][his], atol=1e-6)


def test_same_seed_same_dagger_data(learner, tmp_path):
    cfg = CollectConfig(**dict(SMALL, episodes_per_weather=1), agent="vtgnet", agent_kwargs={"checkpoint": learner},
                        takeover_offset_m=1.0)
    collect(tmp_path / "a", cfg, workers=1, progress=False)
    collect(tmp_path / "b", cfg, workers=1, progress=False)
    a, b = load(tmp_path / "a")[0], load(tmp_path / "b")[0]
    for name in a.keys():
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def test_cli_rejects_a_bad_checkpoint_before_collecting(tmp_path, capsys):
    rc = main(["--out", str(tmp_path / "d"), "--traffic", "empty", "--agent", "vtgnet", "--agent-kwargs",
               json.dumps({"checkpoint": str(tmp_path / "missing.pt")}), "--quiet"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "cannot make agent 'vtgnet'" in err and "missing.pt" in err
    assert not (tmp_path / "d").exists()
    with pytest.raises(SystemExit):
        main(["--out", str(tmp_path / "e"), "--agent-kwargs", "[1, 2]"])
    assert "must be a JSON object" in capsys.readouterr().err
