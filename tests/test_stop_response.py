"""experiments/stop_response.py: does a model plan the expert's stops, and how late."""

import json

import numpy as np
import pytest
import torch

from agents.train.checkpoint import save_checkpoint
from agents.vtgnet import VTGNet
from agents_helpers import fixture_dataset, single_thread, tiny_vtgnet_config  # noqa: F401
from experiments.stop_response import StopResponseConfig, main, response, sample_spacing, stop_events

pytestmark = pytest.mark.usefixtures("single_thread")


def test_events_recall_lag_and_false_stops():
    cfg = StopResponseConfig(data=("x",))
    step = np.arange(0, 40, 2)                       # one episode, a sample every 2 steps (dt 1/15 s)
    episode = np.zeros_like(step)
    speed = np.full(20, 8.0)
    true_v = np.full(20, 8.0)
    true_v[5:10] = 0.0                               # the expert's plan stops for 5 samples
    pred_v = np.full(20, 8.0)
    pred_v[8:10] = 0.5                               # the model's stops 3 samples (6 steps) later
    pred_v[15] = 0.0                                 # and once where the expert drives on
    assert sample_spacing(episode, step) == 2
    events = stop_events(episode, step, (speed > 3) & (true_v < 1.5), gap=2)
    assert [list(e) for e in events] == [[5, 6, 7, 8, 9]]
    r = response(pred_v, true_v, speed, episode, step, 1 / 15, 2, cfg)
    assert (r["stop_samples"], r["events"], r["missed_events"]) == (5, 1, 0)
    assert r["recall"] == pytest.approx(2 / 5) and r["median_lag_s"] == pytest.approx(6 / 15)
    assert r["false_stop_share"] == pytest.approx(1 / 15)
    never = response(np.full(20, 8.0), true_v, speed, episode, step, 1 / 15, 2, cfg)
    assert never["missed_events"] == 1 and never["recall"] == 0.0 and np.isnan(never["median_lag_s"])
    with pytest.raises(ValueError, match="stop-speed"):
        StopResponseConfig(data=("x",), stop_speed=6.0)
    hedged = pred_v.copy()
    hedged[6:8] = 2.0                                # the model's plan ends at 2 m/s two samples earlier
    assert response(hedged, true_v, speed, episode, step, 1 / 15, 2, cfg)["recall"] == pytest.approx(2 / 5)
    loose = StopResponseConfig(data=("x",), plan_stop_speed=2.5)  # a plan ending below 2.5 m/s counts
    r = response(hedged, true_v, speed, episode, step, 1 / 15, 2, loose)
    assert r["recall"] == pytest.approx(4 / 5) and r["median_lag_s"] == pytest.approx(2 / 15)
    with pytest.raises(ValueError, match="plan-stop-speed"):
        StopResponseConfig(data=("x",), plan_stop_speed=-1.0)


def test_cli_on_a_dataset(tmp_path):
    torch.manual_seed(0)
    ckpt = save_checkpoint(tmp_path / "m.pt", "vtgnet", tiny_vtgnet_config(), VTGNet(tiny_vtgnet_config()))
    out = tmp_path / "out"
    assert main(["--data", fixture_dataset(), "--checkpoint", str(ckpt), "--out", str(out)]) == 0
    doc = json.loads((out / "stop_response.json").read_text())
    assert set(doc["variants"]) == {"motion history", "straight history"}
    assert doc["samples"] > 0 and doc["variants"]["motion history"]["moving_samples"] > 0
    assert "recall" in (out / "stop_response.md").read_text()
    assert doc["config"]["out"] == str(out) or doc["config"]["out"].startswith("~")
    assert main(["--data", fixture_dataset(), "--checkpoint", str(tmp_path / "missing.pt")]) == 2
