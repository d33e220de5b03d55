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


def test_collision_response_reads_a_brake_watchs_trace(tmp_path):
    n = 75
    run = tmp_path / "watched"
    _episode(run, "T-Dynamic", 0, "collision", "pedestrian", [10.0] * n, [9.5] * n, [0.0] * n)
    ep = run / "episodes" / "T-Dynamic" / "ep_0000.json"
    doc = json.loads(ep.read_text())
    p = [0.1] * (n - 10) + [0.9] * 10  # it alarmed in the last 0.67 s, too late
    doc["trace"].update(brake_p=[None] + p[1:], brake_alarm=[0.0] * (n - 10) + [1.0] * 10)
    ep.write_text(json.dumps(doc))
    _episode(run, "T-Dynamic", 1, "collision", "pedestrian", [10.0] * n, [9.5] * n, [0.0] * n)
    doc1 = dict(doc, index=1)
    doc1["trace"] = dict(doc["trace"], brake_p=[0.2] * n, brake_alarm=[0.0] * n)
    (run / "episodes" / "T-Dynamic" / "ep_0001.json").write_text(json.dumps(doc1))
    ped = summarise(run, 3.0, 0.05)["pedestrian"]
    assert ped["watch_alarmed"] == 0.5 and ped["watch_p_max"] == pytest.approx(0.55)
    plain = tmp_path / "plain"
    _episode(plain, "T-Dynamic", 0, "collision", "pedestrian", [10.0] * n, [9.5] * n, [0.0] * n)
    assert "watch_alarmed" not in summarise(plain, 3.0, 0.05)["pedestrian"]
    assert response_main(["--run", str(run), str(plain), "--out", str(tmp_path / "out")]) == 0
    md = (tmp_path / "out" / "collision_response.md").read_text()
    assert "| watched | pedestrian | 2 | 10 / 10 / 10 | 9.5 / 9.5 | 0% | 0% | 50% | 0.55 |" in md
    assert "| plain | pedestrian | 1 | 10 / 10 / 10 | 9.5 / 9.5 | 0% | 0% | - | - |" in md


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


def _steps(speed, limit, plan_min, hard=None, blocker="pedestrian"):
    n = len(speed)
    hard = [0.0] * n if hard is None else hard
    return [{"time_s": i / 15.0, "speed_m_s": speed[i], "expert_obstacle_limit_m_s": limit[i], "plan_v_min": plan_min[i],
             "expert_v_min": min(limit[i], speed[i]),
             "expert_hard_decel_m_s2": hard[i], "expert_blocker": blocker if limit[i] < 1e9 else "",
             "expert_reason": "path" if limit[i] < 1e9 else ""} for i in range(n)]


def test_reaction_time_measures_the_experts_lead_and_the_plans_lag():
    from experiments.reaction_time import episode_timing

    inf = float("inf")
    n = 75  # 5 s at 15 Hz; the last row is the step before the impact
    # The expert wants to stop for a walker from step 45 (2 s before the impact, comfortably); the plan
    # slows by the margin 0.4 s later (step 51) and halves the speed 1 s after the warning (step 60).
    limit = [inf] * 30 + [8.5] * 10 + [inf] * 5 + [0.0] * 30  # an earlier, broken stretch is not the warning
    plan = [10.0] * 51 + [8.0] * 9 + [2.0] * 15
    t = episode_timing(_steps([10.0] * n, limit, plan), 5.0, 1.0)
    assert t["warning"] and not t["hard"] and t["blocker"] == "pedestrian" and t["reason"] == "path"
    assert t["lead_s"] == pytest.approx((n - 1 - 45) / 15.0)
    assert t["responded"] and t["delay_s"] == pytest.approx(6 / 15.0)
    assert t["halved"] and t["delay_half_s"] == pytest.approx(15 / 15.0)
    assert t["plan_min_1s_m_s"] == 2.0 and t["expert_min_1s_m_s"] == 0.0  # step 60 is 1 s after the warning
    # Braking beyond comfortable needed at the first warned step: hard. A plan that never slowed: no response.
    t = episode_timing(_steps([10.0] * n, [inf] * 70 + [0.0] * 5, [9.5] * n, hard=[0.0] * 70 + [6.0] * 5), 5.0, 1.0)
    assert t["warning"] and t["hard"] and t["lead_s"] == pytest.approx(4 / 15.0)
    assert not t["responded"] and not t["halved"] and np.isnan(t["delay_s"])
    # A limit above speed - margin is no warning, nor one that ends before the impact (hit from the side).
    for limit in ([9.5] * n, [0.0] * 60 + [inf] * 15):
        t = episode_timing(_steps([10.0] * n, limit, [2.0] * n), 5.0, 1.0)
        assert not t["warning"] and not t["responded"] and np.isnan(t["lead_s"])
    # The warning is looked for only within the window.
    t = episode_timing(_steps([10.0] * n, [0.0] * n, [10.0] * n), 2.0, 1.0)
    assert t["lead_s"] == pytest.approx(2.0, abs=1 / 15.0)


def test_reaction_time_summary_counts_per_class_and_names_the_experts_reasons():
    from experiments.reaction_time import episode_timing, render, summarize

    inf, n = float("inf"), 30
    warned = episode_timing(_steps([10.0] * n, [inf] * 15 + [0.0] * 15, [9.8] * 20 + [3.0] * 10), 5.0, 1.0)
    unwarned = episode_timing(_steps([10.0] * n, [inf] * n, [9.8] * n), 5.0, 1.0)
    recs = [{"collision": "pedestrian", "replay_matches": True, **warned},
            {"collision": "pedestrian", "replay_matches": True, **warned, "reason": "sweep"},
            {"collision": "pedestrian", "replay_matches": True, **unwarned},
            {"collision": "pedestrian", "replay_matches": False, **warned}]
    s = summarize(recs)["pedestrian"]
    assert (s["collisions"], s["replay_mismatches"], s["warned"], s["responded"], s["halved"]) == (3, 1, 2, 2, 2)
    assert s["reasons"] == {"path": 1, "sweep": 1} and s["delay_s"] == pytest.approx(5 / 15.0)
    assert s["plan_min_1s_m_s"] == 3.0 and s["expert_min_1s_m_s"] == 0.0
    row = [line for line in render({"pedestrian": s}, {"run": "r", "window": 5.0, "margin": 1.0}).splitlines()
           if line.startswith("| pedestrian")][0]
    assert row.startswith("| pedestrian | 3 (1 replays differed, left out) | 2 (67%) |") and row.endswith("| path 1, sweep 1 |")


def test_reaction_time_replays_the_run_and_leaves_out_a_replay_that_ends_otherwise(tmp_path, capsys):
    """A made-up run says the expert-plan tracker hit a vehicle; driven again it reaches the goal, so the
    replay is reported as different and left out. The per-episode file lets a rerun skip the replay."""
    from experiments.reaction_time import main

    run = tmp_path / "run"
    bench = {"agent": "expert_plan", "agent_kwargs": {}, "episodes_per_task": 1, "seed": 0, "noise_period_s": 5.0,
             "noise_enabled": True, "route_length_m": [40.0, 60.0], "tasks": ["TrainingConditions-Dynamic"]}
    run.mkdir()
    (run / "benchmark.json").write_text(json.dumps(bench))
    _episode(run, "TrainingConditions-Dynamic", 0, "collision", "vehicle", [5.0] * 3, [5.0] * 3, [0.0] * 3)
    out = tmp_path / "out"
    assert main(["--run", str(run), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "replay ended success/none (left out)" in text
    assert "| vehicle | 0 (1 replays differed, left out) |" in (out / "reaction_time.md").read_text()
    kept = out / "episodes" / "TrainingConditions-Dynamic_0000.json"
    assert json.loads(kept.read_text())["replay_matches"] is False
    kept.write_text(kept.read_text().replace('"replay_outcome": "success/none"', '"replay_outcome": "kept/file"'))
    assert main(["--run", str(run), "--out", str(out)]) == 0
    assert "replay ended kept/file" in capsys.readouterr().out  # read back, not replayed
    assert main(["--run", str(run), "--out", str(out), "--task", "TrainingConditions-Dyn"]) == 0
    assert "(tasks containing `TrainingConditions-Dyn`)" in (out / "reaction_time.md").read_text()
    assert main(["--run", str(run), "--task", "NewVehicle-Dynamic"]) == 2  # the run has none there
    assert "has no pedestrian or vehicle collisions in tasks containing 'NewVehicle-Dynamic'" in capsys.readouterr().err


def test_reaction_time_errors_name_the_problem(tmp_path, capsys):
    from experiments.reaction_time import main

    assert main(["--run", str(tmp_path)]) == 2
    assert "not a benchmark output directory (no benchmark.json)" in capsys.readouterr().err
    (tmp_path / "benchmark.json").write_text("{}")
    assert main(["--run", str(tmp_path)]) == 2
    assert "has no pedestrian or vehicle collisions to replay" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--run", str(tmp_path), "--classes", "static"])
    assert "--classes takes one or more of ['pedestrian', 'vehicle'], got ['static']" in capsys.readouterr().err


def test_collision_response_reads_a_hazard_watchs_trace(tmp_path):
    n = 75  # 5 s at 15 Hz; the window is the last 2 s (30 steps)
    run = tmp_path / "hazard"
    for i, (seen_at, alarm_at) in enumerate(((n - 20, n - 5), (n - 60, None))):
        _episode(run, "T-Dynamic", i, "collision", "pedestrian", [10.0] * n, [9.5] * n, [0.0] * n)
        ep = run / "episodes" / "T-Dynamic" / f"ep_{i:04d}.json"
        doc = json.loads(ep.read_text())
        seen = [None if k < seen_at or k > seen_at + 5 else 8.0 for k in range(n)]  # seen for 6 steps
        alarm = [1.0 if alarm_at is not None and k >= alarm_at else 0.0 for k in range(n)]
        doc["trace"].update(hazard_m=seen, hazard_alarm=alarm)
        ep.write_text(json.dumps(doc))
    ped = summarise(run, 2.0, 0.05)["pedestrian"]
    assert ped["hazard_seen"] == 0.5 and ped["hazard_alarmed"] == 0.5  # the second was seen 4 s before: outside
    assert response_main(["--run", str(run), "--window", "2", "--out", str(tmp_path / "out")]) == 0
    md = (tmp_path / "out" / "collision_response.md").read_text()
    assert "hazard seen | hazard alarmed |" in md and "| 50% | 50% |" in md
