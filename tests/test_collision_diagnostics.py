"""Diagnostics of closed-loop collisions: the plan's speed and the brake before each one
(experiments.collision_response), and a pedestrian's size in the learner's input
(experiments.pedestrian_pixels)."""

import json

import numpy as np
import pytest

from experiments.collision_response import main as response_main
from experiments.collision_response import summarise


def _episode(run, task, index, outcome, collision, speed, plan_min, brake):
    n = len(speed)
    ep = {"task": task, "index": index, "outcome": outcome, "collision": collision,
          "trace": {"time_s": list(np.arange(n) / 15.0), "speed": list(speed),
                    "plan_min_speed_m_s": [None] + list(plan_min[1:]), "brake": list(brake)}}
    d = run / "episodes" / task
    d.mkdir(parents=True, exist_ok=True)
    (d / f"ep_{index:04d}.json").write_text(json.dumps(ep))


def test_collision_response_tells_a_plan_that_never_slowed_from_one_that_did(tmp_path):
    n = 75  # 5 s at 15 Hz
    run = tmp_path / "run"
    # a pedestrian hit at full speed: the plan never slowed, no brake
    _episode(run, "T-Dynamic", 0, "collision", "pedestrian", [10.0] * n, [9.5] * n, [0.0] * n)
    # a vehicle hit while braking: the plan slowed to 2 m/s for the last 2 s, the tracker braked
    speed = np.concatenate([np.full(45, 10.0), np.linspace(10.0, 6.0, 30)])
    plan = np.concatenate([np.full(45, 9.0), np.full(30, 2.0)])
    _episode(run, "T-Dynamic", 1, "collision", "vehicle", speed, plan, (plan < 5).astype(float) * 0.6)
    _episode(run, "T-Dynamic", 2, "success", "none", [10.0] * n, [2.0] * n, [0.9] * n)  # not a collision
    out = summarise(run, 3.0, 0.05)
    assert set(out) == {"pedestrian", "vehicle"}
    ped, veh = out["pedestrian"], out["vehicle"]
    assert ped["collisions"] == 1 and ped["plan_slowed"] == 0.0 and ped["braked"] == 0.0 and ped["speed_m_s"] == 10.0
    assert veh["plan_slowed"] == 1.0 and veh["braked"] == 1.0 and veh["plan_min_1s"] == 2.0 and veh["speed_m_s"] == 6.0
    assert response_main(["--run", str(run), "--out", str(tmp_path / "out")]) == 0
    assert "| run | pedestrian | 1 | 10 / 10 / 10 |" in (tmp_path / "out" / "collision_response.md").read_text()


def test_collision_response_errors_name_the_problem(tmp_path, capsys):
    assert response_main(["--run", str(tmp_path)]) == 2
    assert "not a benchmark directory" in capsys.readouterr().err
    run = tmp_path / "old"
    _episode(run, "T-Dynamic", 0, "collision", "vehicle", [1.0] * 5, [1.0] * 5, [0.0] * 5)
    ep = run / "episodes" / "T-Dynamic" / "ep_0000.json"
    doc = json.loads(ep.read_text())
    del doc["trace"]["brake"]
    ep.write_text(json.dumps(doc))
    assert response_main(["--run", str(run)]) == 2
    assert "no ['brake'] trace" in capsys.readouterr().err


def test_a_pedestrian_shrinks_with_distance_and_grows_with_the_input_size():
    from experiments.pedestrian_pixels import PedestrianPixelsConfig, measure

    res = measure(PedestrianPixelsConfig(distances=(10.0, 30.0), sizes=("64x144", "88x200"), episodes=1,
                                         weathers=("clear_day",)))
    rows = {(r["size"], r["distance_m"]): r for r in res["rows"]}
    assert rows["64x144", 10.0]["pixels"] > rows["64x144", 30.0]["pixels"] > 0
    assert rows["88x200", 10.0]["pixels"] > rows["64x144", 10.0]["pixels"]
    assert rows["88x200", 10.0]["height_px"] > rows["64x144", 10.0]["height_px"] >= 8  # a 1.6-1.9 m person at 10 m
    assert rows["64x144", 10.0]["contrast_clear_day"] > 20


def test_pedestrian_pixels_rejects_bad_sizes_and_weathers():
    from experiments.pedestrian_pixels import PedestrianPixelsConfig

    with pytest.raises(ValueError, match="--sizes is HxW"):
        PedestrianPixelsConfig(sizes=("64-144",))
    with pytest.raises(ValueError, match="unknown weathers \\['snow'\\]"):
        PedestrianPixelsConfig(weathers=("snow",))
