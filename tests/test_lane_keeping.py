"""experiments.lane_keeping: turn cuts, turn speeds and the drift after a perturbation, from benchmark traces."""

import json

import numpy as np

from experiments.lane_keeping import compute, kick_drifts, main, turn_cuts, LaneKeepingConfig
from vtg_gym.routing.command import Command

HZ = 10.0
L, R, S = int(Command.LEFT), int(Command.RIGHT), int(Command.STRAIGHT)


def _episode(run, task, index, commands, offset, noise, speed=8.0):
    n = len(commands)
    ep = {"task": task, "index": index, "outcome": "success", "collision": "none", "success": True,
          "trace": {"time_s": (np.arange(n) / HZ).tolist(), "speed": [float(speed)] * n, "command": list(commands),
                    "lane_offset_m": list(map(float, offset)), "noise": list(map(bool, noise))}}
    d = run / "episodes" / task
    d.mkdir(parents=True, exist_ok=True)
    (d / f"ep_{index:04d}.json").write_text(json.dumps(ep))


def test_turn_cuts_read_the_offset_towards_each_turns_inside():
    command = np.array([S, L, L, L, S, R, R, S])
    offset = np.array([0.0, 0.5, 1.5, -0.2, 0.0, -0.8, 0.3, 0.0])  # left positive
    assert turn_cuts(command, offset, Command.LEFT) == [1.5]
    assert turn_cuts(command, offset, Command.RIGHT) == [0.8]


def test_kick_drift_counts_only_perturbations_on_the_straight():
    n = 100
    command, noise, offset = np.full(n, S), np.zeros(n, bool), np.zeros(n)
    noise[30:35] = True
    offset[30:60] = np.linspace(0.1, 1.0, 30)  # 0.1 m at the kick's start, 1.0 m at most within 3 s
    noise[80:82] = True  # too near the end: no 3 s after it
    assert np.allclose(kick_drifts(command, offset, noise, 1 / HZ), [0.9])
    command[40] = L  # a turn within 3 s of the kick: not a straight kick
    assert kick_drifts(command, offset, noise, 1 / HZ) == []


def test_lane_keeping_report_per_run_and_task(tmp_path):
    run = tmp_path / "agent"
    n = 120
    commands = [S] * 30 + [L] * 20 + [S] * 70
    offset = np.zeros(n)
    offset[30:50] = 2.0  # cuts the left turn by 2 m
    noise = np.zeros(n, bool)
    noise[80:85] = True
    offset[80:110] = np.linspace(0.0, 0.6, 30)
    _episode(run, "T-Empty", 0, commands, offset, noise)
    _episode(run, "T-Dynamic", 1, [S] * n, np.zeros(n), np.zeros(n, bool), speed=0.5)
    rows = {r["task"]: r for r in compute(LaneKeepingConfig(run=(f"mine={run}",)))}
    empty = rows["T-Empty"]
    assert (empty["left_cut_m"], empty["right_cut_m"], empty["left_speed_m_s"]) == (2.0, None, 8.0)
    assert empty["kicks"] == 1 and abs(empty["kick_drift_median_m"] - 0.6) < 1e-9
    assert rows["T-Dynamic"]["kicks"] == 0 and rows["T-Dynamic"]["kick_drift_p90_m"] is None
    assert main(["--run", f"mine={run}", "--task", "Empty", "--out", str(tmp_path / "out")]) == 0
    text = (tmp_path / "out" / "lane_keeping.md").read_text()
    assert "| mine | T-Empty | 1 | 2.00 | - | 8.00 | - | 1 | 0.60 | 0.60 |" in text and "T-Dynamic" not in text
    assert main(["--run", str(tmp_path / "nothing")]) == 2  # not a benchmark directory: an error
