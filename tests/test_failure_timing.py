"""experiments.failure_timing: failures set against the time since the last steering perturbation."""

import json

import numpy as np
import pytest

from experiments.failure_timing import bin_names, main, step_bins, summarise

HZ = 15.0


def _noise(n: int) -> list[bool]:
    """A perturbation from 5 s to 5.4 s of every 5 s (the benchmark's period)."""
    t = np.arange(n) / HZ
    return [bool((ti % 5.0) < 0.4 and ti >= 5.0) for ti in t]


def _episode(run, task, index, seconds, outcome, collision="none", speed=10.0):
    n = int(round(seconds * HZ))
    ep = {"task": task, "index": index, "outcome": outcome, "collision": collision, "success": outcome == "success",
          "trace": {"time_s": list(np.arange(n) / HZ), "speed": [speed] * n, "noise": _noise(n)}}
    d = run / "episodes" / task
    d.mkdir(parents=True, exist_ok=True)
    (d / f"ep_{index:04d}.json").write_text(json.dumps(ep))


def test_step_bins_count_from_the_end_of_the_last_perturbation():
    t = np.arange(10) * 1.0
    noise = np.array([0, 0, 1, 1, 0, 0, 0, 0, 0, 0], bool)  # on 2-3 s, ended at 4 s
    assert bin_names((2.0, 5.0)) == ["during", "0-2 s", "2-5 s", "over 5 s", "none yet"]
    # before it: none yet; during; 4, 5 s: 0-2 s after; 6-8 s: 2-5 s; 9 s: over 5 s
    assert step_bins(t, noise, (2.0, 5.0)).tolist() == [4, 4, 0, 0, 1, 1, 2, 2, 2, 3]


def test_failures_are_set_against_the_driving_time_of_each_bin(tmp_path):
    run = tmp_path / "agent"
    # ends 0.3 s after the 10 s perturbation ended (10.4 s): the first bin after a perturbation
    _episode(run, "T-Empty", 0, 10.7, "collision", "static", speed=11.0)
    _episode(run, "T-Empty", 1, 10.2, "off_route", speed=9.0)          # during the 10 s perturbation
    _episode(run, "T-Dynamic", 2, 13.0, "collision", "pedestrian")      # 2.6 s after: 2-5 s
    _episode(run, "T-Dynamic", 3, 30.0, "success")                      # driving only, no failure
    out = summarise(run, (2.0, 5.0))
    assert out["episodes"] == 4 and out["failures"] == 3
    assert out["failures_per_bin"] == [1, 1, 1, 0, 0]
    assert out["failures_by_outcome"] == {"static": [0, 1, 0, 0, 0], "off_route": [1, 0, 0, 0, 0],
                                          "pedestrian": [0, 0, 1, 0, 0]}
    assert out["median_speed_at_failure_m_s"] == 10.0
    assert abs(sum(out["driving_share"]) - 1.0) < 0.01
    assert out["driving_share"][4] > 0.3  # the first 5 s of every episode precede any perturbation
    dynamic = summarise(run, (2.0, 5.0), task="Dynamic")
    assert dynamic["episodes"] == 2 and dynamic["failures_per_bin"] == [0, 0, 1, 0, 0]
    assert main(["--run", f"mine={run}", "--out", str(tmp_path / "out")]) == 0
    text = (tmp_path / "out" / "failure_timing.md").read_text()
    assert "| mine | 4 | 3 | 33% (" in text and "| mine | static | 0 | 1 | 0 | 0 | 0 |" in text


def test_failure_timing_errors_name_the_problem(tmp_path, capsys):
    assert main(["--run", str(tmp_path)]) == 2
    assert "not a benchmark directory" in capsys.readouterr().err
    run = tmp_path / "a"
    _episode(run, "T-Empty", 0, 8.0, "timeout")
    assert main(["--run", str(run), "--task", "Dynamic"]) == 2
    assert "no episode of a task containing 'Dynamic'" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # the command line's own check, before anything is read
        main(["--run", str(run), "--edges", "5", "2"])
    assert "strictly increasing" in capsys.readouterr().err
    other = tmp_path / "b" / "a"
    _episode(other, "T-Empty", 0, 8.0, "timeout")
    assert main(["--run", str(run), str(other)]) == 2
    assert "distinct names" in capsys.readouterr().err
    ep = run / "episodes" / "T-Empty" / "ep_0000.json"
    doc = json.loads(ep.read_text())
    del doc["trace"]["noise"]
    ep.write_text(json.dumps(doc))
    assert main(["--run", str(run)]) == 2
    assert "no noise trace" in capsys.readouterr().err
