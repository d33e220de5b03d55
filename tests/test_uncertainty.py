"""The uncertainty study (experiments/uncertainty.py) and VTGNet's safe-stop option."""

import json

import gymnasium as gym
import numpy as np
import pytest
import torch

import vtg_gym  # noqa: F401
from agents.registry import get as get_model
from agents.train.checkpoint import save_checkpoint
from agents_helpers import fixture_dataset, scratch_dir, tiny_config
from experiments.uncertainty import (SWEEP_QUANTILES, alarm_times, capture, main, normal_window_rate, safe_stop_effect,
                                     sigma_by_speed, sweep, validation_sigma)
from vtg_gym.agent import make_agent


def _episode(task, index, outcome, sigma, collision="none", dt=0.5, km=0.2):
    t = list(np.arange(len(sigma)) * dt)
    return {"task": task, "index": index, "outcome": outcome, "collision": collision, "time_s": t[-1] + dt,
            "trace": {"time_s": t, "sigma_m": sigma, "route_progress_m": list(np.linspace(0, km * 1000, len(sigma))),
                      "speed": [5.0] * len(sigma), "noise": [False] * len(sigma)}}


def test_alarms_merge_rises_within_a_second():
    t = np.arange(10) * 0.25
    s = np.array([0, 2, 0, 2, 0, 0, 0, 0, 2, 2])
    assert alarm_times(t, s, 1.0) == [0.25, 2.0]


def test_capture_counts_flags_before_failures_and_alarms_per_km():
    eps = {
        "A/0000": _episode("A", 0, "collision", [0.1] * 10 + [0.9, 0.1], collision="static"),  # flagged
        "A/0001": _episode("A", 1, "off_route", [0.9] + [0.1] * 11),                         # too early
        "A/0002": _episode("A", 2, "success", [0.1, 0.9, 0.1, 0.1, 0.1, 0.9, 0.1], km=0.5),   # 2 alarms
        "A/0003": _episode("A", 3, "timeout", [0.1] * 5),
    }
    c = capture(eps, threshold=0.5, window_s=2.0)
    assert (c["failures"], c["flagged"], c["timeouts"], c["successes"]) == (2, 1, 1, 1)
    assert c["by_kind"] == {"off_route": {"flagged": 0, "failures": 1}, "static": {"flagged": 1, "failures": 1}}
    assert c["false_alarms"] == 2 and c["false_alarms_per_km"] == pytest.approx(4.0)
    stop = dict(eps, **{"A/0000": _episode("A", 0, "success", [0.1] * 3), "A/0002": _episode("A", 2, "timeout", [0.1])})
    s = safe_stop_effect(eps, stop)
    assert (s["failures_prevented"], s["new_timeouts"], s["successes_lost"]) == (1, 1, 1)
    # a safe-stop run of another --episodes-per-task drove other weathers under the same indices: refused
    for ep in eps.values():
        ep.update(seed=7, weather="clear_day")
    stop = {k: dict(v, weather="clear_sunset" if k == "A/0003" else "clear_day") for k, v in eps.items()}
    with pytest.raises(ValueError, match=r"drove A/0003 in another weather \(clear_sunset, the reference's clear_day"):
        safe_stop_effect(eps, stop)


def test_normal_window_rate_and_the_threshold_sweep():
    sigma = [0.1] * 20
    sigma[2] = 0.9  # t = 1.0 s of a 10 s successful episode: in the windows starting at 0 and 1 s of the 8
    eps = {"A/0000": _episode("A", 0, "success", sigma),
           "A/0001": _episode("A", 1, "collision", [0.1] * 6 + [0.5], collision="static")}
    assert normal_window_rate(eps, 0.5, 2.0) == pytest.approx(2 / 8)
    assert normal_window_rate(eps, 0.95, 2.0) == 0.0
    rows = sweep(eps, np.linspace(0.0, 1.0, 101), 2.0)
    assert [r["quantile"] for r in rows] == list(SWEEP_QUANTILES)
    assert rows[0]["threshold_m"] == pytest.approx(0.5) and rows[-1]["threshold_m"] == pytest.approx(0.99)
    assert rows[0]["flagged_share"] == 0.0  # 0.5 is not above 0.5
    low = sweep(eps, np.full(10, 0.2), 2.0)[0]
    assert low["flagged_share"] == 1.0 and low["normal_window_rate"] == pytest.approx(2 / 8)


def test_sigma_by_speed_bins_every_step_and_the_failures_last_seconds():
    stopped = _episode("A", 0, "success", [2.0, 2.0, 0.1, 0.1])
    stopped["trace"]["speed"] = [0.0, 0.0, 10.0, 10.0]
    crash = _episode("A", 1, "collision", [0.2] * 8, collision="static")  # 4 s at 5 m/s, the last 2 s a failure's
    rows = {r["speed_lo"]: r for r in sigma_by_speed({"a": stopped, "b": crash}, threshold=1.0)}
    assert rows[0.0]["step_share"] == pytest.approx(2 / 12) and rows[0.0]["above_share"] == 1.0
    assert rows[3.0]["step_share"] == pytest.approx(8 / 12) and rows[3.0]["median_sigma_m"] == pytest.approx(0.2)
    assert rows[3.0]["failure_window_share"] == 1.0 and rows[9.0]["above_share"] == 0.0
    assert sum(r["step_share"] for r in rows.values()) == pytest.approx(1.0)


def test_cli_on_a_run_directory(tmp_path):
    for key, doc in {"A/0000": _episode("A", 0, "collision", [0.1, 0.9], collision="vehicle"),
                     "A/0001": _episode("A", 1, "success", [0.1, 0.2])}.items():
        path = tmp_path / "run" / "episodes" / "A" / f"ep_{int(key[-4:]):04d}.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(doc))
    assert main(["--run", str(tmp_path / "run"), "--threshold", "0.5", "--out", str(tmp_path / "out")]) == 0
    doc = json.loads((tmp_path / "out" / "uncertainty.json").read_text())
    assert doc["capture"]["flagged"] == 1 and doc["capture"]["false_alarms"] == 0
    assert "the paper: 80%" in (tmp_path / "out" / "uncertainty.md").read_text()
    assert main(["--run", str(tmp_path / "run"), "--out", str(tmp_path / "o2")]) == 2  # no threshold, no data
    # the safe-stop run set against a base run of its own episodes (--safe-stop-base), not against --run
    for name, outcome in (("base", "collision"), ("stop", "success")):
        path = tmp_path / name / "episodes" / "A" / "ep_0000.json"
        path.parent.mkdir(parents=True)
        path.write_text(json.dumps(dict(_episode("A", 0, outcome, [0.1, 0.2], collision="static"), weather="wet_noon")))
    (tmp_path / "stop" / "benchmark.json").write_text(json.dumps(
        {"agent": "vtgnet", "agent_kwargs": {"ensemble_checkpoints": ["a.pt"], "safe_stop_spread_m": 1.36}}))
    argv = ["--run", str(tmp_path / "run"), "--threshold", "0.5", "--safe-stop-run", str(tmp_path / "stop")]
    assert main(argv + ["--safe-stop-base", str(tmp_path / "base"), "--out", str(tmp_path / "o3")]) == 0
    s = json.loads((tmp_path / "o3" / "uncertainty.json").read_text())["safe_stop"]
    assert (s["episodes"], s["failures_prevented"], s["successes_lost"]) == (1, 1, 0)
    md = (tmp_path / "o3" / "uncertainty.md").read_text()
    assert "without it, on the 1 episodes both runs hold" in md
    assert "## Safe-stop at the plans' spread > 1.360 m" in md  # the run's own setting, not --threshold's sigma
    (tmp_path / "run" / "episodes" / "A" / "ep_0000.json").write_text(json.dumps(dict(
        _episode("A", 0, "collision", [0.1, 0.9], collision="vehicle"), weather="clear_day")))
    assert main(argv + ["--out", str(tmp_path / "o4")]) == 2  # --run drove episode 0 in another weather


def test_safe_stop_brakes_while_the_plan_is_uncertain():
    torch.manual_seed(0)
    cfg = tiny_config("vtgnet")
    ckpt = str(save_checkpoint(scratch_dir("safe") / "best.pt", "vtgnet", cfg, get_model("vtgnet").make(cfg)))
    with pytest.raises(ValueError, match="safe_stop_sigma_m"):
        make_agent("vtgnet", checkpoint=ckpt, safe_stop_sigma_m=-1)
    env = gym.make("vtg_gym/Drive-v0", route_length_m=(60, 100), camera={"height": 32, "width": 48})
    try:
        for threshold, stops in ((1e-6, True), (1e6, False)):
            agent = make_agent("vtgnet", checkpoint=ckpt, safe_stop_sigma_m=threshold)
            obs, info = env.reset(seed=0)
            agent.reset(env)
            a = agent.act(obs, info)
            assert agent.signals()["safe_stop"] == float(stops)
            assert agent.signals()["sigma_m"] == agent.last_uncertainty > 0
            if stops:  # from rest it holds the brake, whatever the untrained plan says
                assert a[1] == 0.0 and a[2] == 1.0
    finally:
        env.close()


def test_committed_results_show_home_as_tilde():
    from pathlib import Path

    from experiments.paths import portable

    assert portable(Path.home() / "vtg_runs" / "run") == "~/vtg_runs/run"
    assert portable("~/vtg_runs/run") == "~/vtg_runs/run"
    assert portable("/nonexistent_root_dir/run") == "/nonexistent_root_dir/run"


def test_threshold_from_validation_or_from_a_held_out_dataset(tmp_path):
    torch.manual_seed(0)
    cfg = tiny_config("vtgnet")
    ckpt = str(save_checkpoint(scratch_dir("thr") / "best.pt", "vtgnet", cfg, get_model("vtgnet").make(cfg)))
    data = [fixture_dataset()]
    val, every = validation_sigma(ckpt, data), validation_sigma(ckpt, data, "all")
    assert 0 < len(val) < len(every) and np.all(every > 0)
    run = tmp_path / "run" / "episodes" / "A" / "ep_0000.json"
    run.parent.mkdir(parents=True)
    run.write_text(json.dumps(_episode("A", 0, "success", [0.1, 0.2])))
    assert main(["--checkpoint", ckpt, "--data", *data, "--split", "all", "--run", str(tmp_path / "run"),
                 "--out", str(tmp_path / "out")]) == 0
    doc = json.loads((tmp_path / "out" / "uncertainty.json").read_text())
    assert doc["validation_split"] == "all" and doc["validation_samples"] == len(every)
    assert doc["threshold_m"] == pytest.approx(float(np.quantile(every, 0.99)), rel=1e-5)
    assert f"quantile of {len(every)} held-out samples" in (tmp_path / "out" / "uncertainty.md").read_text()
    assert [r["quantile"] for r in doc["sweep"]] == list(SWEEP_QUANTILES)


def test_other_signals_trade_off_on_the_run_and_a_missing_trace_is_named(tmp_path):
    from experiments.uncertainty import signal_sweep

    ok = _episode("A", 0, "success", [0.1] * 20)
    ok["trace"]["plan_jump_m"] = [None] + list(np.linspace(0.0, 0.5, 19))       # normal driving: up to 0.5 m
    crash = _episode("A", 1, "collision", [0.1] * 10, collision="static")
    crash["trace"]["plan_jump_m"] = [None] + [0.1] * 7 + [2.0, 0.1]             # a jump 1 s before the end
    rows = signal_sweep({"a": ok, "b": crash}, "plan_jump_m", 2.0)
    assert [r["quantile"] for r in rows] == list(SWEEP_QUANTILES)
    assert rows[-1]["threshold"] == pytest.approx(np.quantile(np.linspace(0.0, 0.5, 19), 0.99))
    assert all(r["flagged_share"] == 1.0 for r in rows)                         # the jump is above every quantile
    rates = [r["normal_window_rate"] for r in rows]
    assert rates[0] > 0.3 and rates == sorted(rates, reverse=True) and rates[-1] < rates[0]
    with pytest.raises(ValueError, match="no 'sigma_lat_m' trace"):
        signal_sweep({"a": ok, "b": crash}, "sigma_lat_m", 2.0)
    for key, doc in {"A/0000": ok, "A/0001": crash}.items():
        path = tmp_path / "run" / "episodes" / "A" / f"ep_{int(key[-4:]):04d}.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(doc))
    assert main(["--run", str(tmp_path / "run"), "--threshold", "0.5", "--signals", "plan_jump_m",
                 "--out", str(tmp_path / "out")]) == 0
    assert "plan jump since the last step" in (tmp_path / "out" / "uncertainty.md").read_text()


def _write_run(root, docs):
    for doc in docs:
        path = root / "episodes" / doc["task"] / f"ep_{doc['index']:04d}.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(doc))
    return str(root)


def test_a_signals_threshold_held_out_on_a_validation_run(tmp_path):
    """--signal-threshold-run: each signal's threshold is its quantile over another run's successful
    driving, and the capture (by class) and false alarms on --run are reported at it."""
    def ep(index, outcome, spread, seed, collision="none"):
        doc = dict(_episode("A", index, outcome, [0.1] * len(spread), collision=collision), seed=seed)
        doc["trace"]["ensemble_spread_m"] = spread
        return doc

    val = _write_run(tmp_path / "val", [ep(0, "success", list(np.linspace(0.0, 1.0, 21)), seed=100)])
    run = _write_run(tmp_path / "run", [
        ep(0, "collision", [0.1] * 8 + [1.5, 0.1], seed=1, collision="static"),   # above 0.99 of val (0.99)
        ep(1, "collision", [0.1] * 10, seed=2, collision="pedestrian"),            # never above
        ep(2, "success", [0.1] * 5 + [2.0] + [0.1] * 5, seed=3)])                 # one false alarm
    argv = ["--run", run, "--threshold", "0.5", "--signals", "ensemble_spread_m", "--quantile", "0.99"]
    assert main(argv + ["--signal-threshold-run", val, "--out", str(tmp_path / "out")]) == 0
    c = json.loads((tmp_path / "out" / "uncertainty.json").read_text())["signal_capture"]["ensemble_spread_m"]
    assert c["threshold"] == pytest.approx(0.99)
    assert (c["failures"], c["flagged"], c["false_alarms"]) == (2, 1, 1)
    assert c["by_kind"] == {"pedestrian": {"flagged": 0, "failures": 1}, "static": {"flagged": 1, "failures": 1}}
    md = (tmp_path / "out" / "uncertainty.md").read_text()
    assert "held-out threshold" in md and "pedestrian 0 / 1, static 1 / 1" in md
    assert main(argv[:4] + ["--signal-threshold-run", val, "--out", str(tmp_path / "o2")]) == 2  # no --signals
    assert main(argv + ["--signal-threshold-run", run, "--out", str(tmp_path / "o3")]) == 2     # not held out
