"""experiments.failure_place: failures set against the part of the route, and the lane offset before them."""

import json

import numpy as np
import pytest

from experiments.failure_place import main, offset_before, summarise
from vtg_gym.routing.route_parts import PARTS, step_parts, turn_steps

HZ = 10.0
L, R, S = 0, 1, 2


def _episode(run, task, index, commands, outcome, collision="none", drift=0.0):
    """One episode of 10 m of route a second (the speed reads 5 m/s in turns, 10 m/s elsewhere), one step per
    command; the lane offset grows by ``drift`` m per second."""
    n = len(commands)
    t = np.arange(n) / HZ
    ep = {"task": task, "index": index, "outcome": outcome, "collision": collision, "success": outcome == "success",
          "trace": {"time_s": t.tolist(), "route_progress_m": (10.0 * t).tolist(), "speed": [5.0 if c != S else 10.0 for c in commands],
                    "noise": [False] * n, "command": list(commands), "lane_offset_m": (drift * t).tolist()}}
    d = run / "episodes" / task
    d.mkdir(parents=True, exist_ok=True)
    (d / f"ep_{index:04d}.json").write_text(json.dumps(ep))


def test_step_parts_mark_turns_and_the_seconds_after_them():
    t = np.arange(8) * 1.0
    cmd = np.array([S, L, L, S, S, S, S, R])
    # 3, 4, 5 s are within 3 s of the left turn's last step (2 s); 6 s is not
    assert [PARTS[p] for p in step_parts(t, cmd, 3.0)] == [
        "straight", "left", "left", "after turn", "after turn", "after turn", "straight", "right"]
    assert turn_steps(t, cmd).tolist() == [False, True, True, True, True, True, False, True]
    assert offset_before(t, np.arange(8) * -0.5, 2.0) == 2.5 and offset_before(t, np.zeros(8), 9.0) is None


def test_failures_are_set_against_the_route_driven_in_each_part(tmp_path):
    run = tmp_path / "agent"
    _episode(run, "T-Empty", 0, [S] * 100 + [L] * 20, "collision", "static", drift=0.2)  # ends in a left turn
    _episode(run, "T-Empty", 1, [S] * 50 + [R] * 20 + [S] * 10, "off_route")  # 1 s after a right turn
    _episode(run, "T-Dynamic", 2, [S] * 300, "success")                          # driving only
    out = summarise(run, after_turn_s=3.0, lookback_s=(3.0, 1.0))
    assert out["episodes"] == 3 and out["failures"] == 2 and out["failures_per_part"] == [1, 0, 1, 0]
    assert out["failures_by_class"] == {"static": [1, 0, 0, 0], "off_route": [0, 0, 1, 0]}
    # metres of route progress: 10 m a second, i.e. 1 m a step (the first step of each episode adds none)
    assert out["driven_km"] == [0.02, 0.02, 0.01, 0.447]
    assert out["failures_per_km"] == [50.0, 0.0, 100.0, 0.0]
    assert out["median_speed_m_s"] == [5.0, 5.0, 10.0, 10.0]
    # episode 0 drifts 0.2 m/s and ends at 11.9 s: read at 8.9 s (1.78 m), 10.9 s (2.18 m) and 11.9 s (2.38 m)
    first = out["failure_list"][0]
    assert (first["part"], first["3 s before"], first["1 s before"], first["at the end"]) == ("left", 1.78, 2.18, 2.38)
    assert out["failure_offset_median_m"]["at the end"] == 1.19  # the median of 2.38 and 0
    assert out["driving_offset_m"]["median"] == 0.0
    dynamic = summarise(run, task="Dynamic")
    assert dynamic["failures"] == 0 and dynamic["failures_per_km"][3] == 0.0
    assert dynamic["median_speed_m_s"] == [None, None, None, 10.0]  # it drove no turn
    assert main(["--run", f"mine={run}", "--out", str(tmp_path / "out")]) == 0
    text = (tmp_path / "out" / "failure_place.md").read_text()
    assert "| mine | 3 | 2 | 50% (4%), 50/km |" in text and "| mine | static | 1 | 0 | 0 | 0 |" in text


def test_failure_place_errors_name_the_problem(tmp_path, capsys):
    assert main(["--run", str(tmp_path)]) == 2
    assert "not a benchmark directory" in capsys.readouterr().err
    run = tmp_path / "a"
    _episode(run, "T-Empty", 0, [S] * 30, "timeout")
    assert main(["--run", str(run), "--task", "Dynamic"]) == 2
    assert "no episode of a task containing 'Dynamic'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--run", str(run), "--lookback-s", "0"])
    assert "--lookback-s must be positive" in capsys.readouterr().err
    ep = run / "episodes" / "T-Empty" / "ep_0000.json"
    doc = json.loads(ep.read_text())
    del doc["trace"]["command"]
    ep.write_text(json.dumps(doc))
    assert main(["--run", str(run)]) == 2
    assert "no command trace" in capsys.readouterr().err
