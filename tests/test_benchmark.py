"""The AddNoise benchmark: tasks, seeds, the agent registry, results files, resuming."""

import csv
import json

import numpy as np
import pytest

from vtg_gym.agent import agent_arguments, agent_spec, available_agents, make_agent, register_agent
from vtg_gym.benchmark.cli import main
from vtg_gym.benchmark.metrics import aggregate, format_table, sign_test, wilson_interval
from vtg_gym.benchmark.runner import BenchmarkConfig, BenchmarkError, run_benchmark
from vtg_gym.benchmark.tasks import TASKS, parse_tasks, task_episodes
from vtg_gym.expert import ExpertAgent

SHORT = (100.0, 150.0)


def test_the_six_tasks_of_table_iv():
    assert {n: (t.vehicle, t.town, t.traffic) for n, t in TASKS.items()} == {
        "TrainingConditions-Empty": ("car", "Town01", "empty"),
        "TrainingConditions-Dynamic": ("car", "Town01", "dynamic"),
        "NewVehicle-Empty": ("motorcycle", "Town01", "empty"),
        "NewVehicle-Dynamic": ("motorcycle", "Town01", "dynamic"),
        "NewVehicleTown-Empty": ("motorcycle", "Town02", "empty"),
        "NewVehicleTown-Dynamic": ("motorcycle", "Town02", "dynamic"),
    }
    assert parse_tasks(["empty"]) == ["TrainingConditions-Empty", "NewVehicle-Empty", "NewVehicleTown-Empty"]
    with pytest.raises(ValueError, match="valid tasks"):
        parse_tasks(["Training"])


def test_episodes_12_per_weather_and_seeds_independent_of_the_rest():
    eps = task_episodes("NewVehicle-Empty", 60, seed=0)
    weathers = [e.spec.weather for e in eps]
    assert all(weathers.count(w) == 12 for w in set(weathers)) and len(set(weathers)) == 5
    assert [e.spec.seed for e in eps] == [e.spec.seed for e in task_episodes("NewVehicle-Empty", 60, seed=0)]
    assert len({e.spec.seed for e in eps}) == 60
    other = task_episodes("TrainingConditions-Empty", 60, seed=0)
    assert {e.spec.seed for e in eps}.isdisjoint({e.spec.seed for e in other})
    assert eps[0].spec.seed != task_episodes("NewVehicle-Empty", 60, seed=1)[0].spec.seed


def test_sign_test_of_paired_episodes():
    """Exact two-sided binomial tail: 5 to 0 is 2 / 32, 7 to 4 is 2 * 562 / 2048, even splits and no
    differing episode say nothing (1.0), and the test is symmetric; negative counts are refused."""
    assert sign_test(5, 0) == pytest.approx(0.0625) and sign_test(0, 5) == sign_test(5, 0)
    assert sign_test(7, 4) == pytest.approx(2 * 562 / 2048)
    assert sign_test(10, 0) == pytest.approx(2 / 1024)
    assert sign_test(0, 0) == 1.0 and sign_test(3, 3) == 1.0 and sign_test(1, 0) == 1.0
    with pytest.raises(ValueError, match="must be >= 0"):
        sign_test(-1, 2)


def test_wilson_interval_and_aggregate():
    lo, hi = wilson_interval(60, 60)
    assert hi == 1.0 and 0.93 < lo < 0.95
    lo, hi = wilson_interval(30, 60)
    assert lo == pytest.approx(0.3773, abs=1e-3) and hi == pytest.approx(0.6227, abs=1e-3)
    rows = [dict(outcome="success", collision="none", route_completion=1.0, time_s=30.0),
            dict(outcome="collision", collision="static", route_completion=0.5, time_s=12.0),
            dict(outcome="timeout", collision="none", route_completion=0.7, time_s=80.0)]
    r = aggregate(rows)
    assert r["success_rate"] == pytest.approx(1 / 3) and r["episodes"] == 3 and r["timeouts"] == 1
    assert r["collisions"] == {"static": 1, "vehicle": 0, "pedestrian": 0}
    assert r["route_completion"] == pytest.approx(2.2 / 3)
    table = format_table("expert", {"TrainingConditions-Empty": r})
    assert "Training Conditions" in table and "33.3" in table


class ConstantAgent:
    """Drives straight on, full throttle: crashes or leaves the route."""

    needs_camera = False

    def reset(self, env):
        pass

    def act(self, obs, info):
        return np.array([0.0, 1.0, 0.0], np.float32)


def make_constant():
    return ConstantAgent()


def test_registry(tmp_path):
    assert "expert" in available_agents()
    assert isinstance(make_agent("expert"), ExpertAgent)
    assert isinstance(make_agent("vtg_gym.expert:ExpertAgent", lookahead_min_m=2.5), ExpertAgent)
    with pytest.raises(ValueError, match="registered agents are"):
        make_agent("no-such-agent")
    with pytest.raises(ValueError, match="cannot import"):
        make_agent("no.such.module:factory")
    register_agent("constant-test", make_constant, overwrite=True)
    assert agent_spec("constant-test").endswith(":make_constant")
    register_agent("lambda-test", lambda: ConstantAgent(), overwrite=True)
    with pytest.raises(ValueError, match="module-level"):
        agent_spec("lambda-test")
    with pytest.raises(ValueError, match="already registered"):
        register_agent("expert", make_constant)
    with pytest.raises(TypeError, match="Agent protocol"):
        register_agent("broken-test", lambda: object(), overwrite=True)
        make_agent("broken-test")


def test_agent_arguments_name_the_defaults_a_run_drives_with():
    from agents.closed_loop.drivers import PLAN_FUSION_S

    args = agent_arguments("vtgnet")
    assert args["plan_fusion_s"] == PLAN_FUSION_S and args["checkpoint"] == "" and args["tracker"] is None
    assert list(args)[:2] == ["checkpoint", "threads"]  # the factory's order
    assert agent_arguments("vtgnet", {"plan_fusion_s": 0})["plan_fusion_s"] == 0
    assert agent_arguments("vtg_gym.expert:ExpertAgent", {"lookahead_min_m": 2.5}) == {"config": None,
                                                                                       "lookahead_min_m": 2.5}
    with pytest.raises(TypeError, match="takes \\['checkpoint', 'threads'.*'bogus'"):
        agent_arguments("vtgnet", {"bogus": 1})


def test_benchmark_run_results_and_resume(tmp_path, capsys):
    out = tmp_path / "bench"
    cfg = BenchmarkConfig(agent="expert", tasks=("NewVehicle-Empty",), episodes_per_task=2, route_length_m=SHORT)
    run = run_benchmark(out, cfg, workers=1, progress=False)
    res = json.loads((out / "results.json").read_text())
    cell = res["NewVehicle-Empty"]
    assert set(cell) >= {"success_rate", "episodes", "ci95", "route_completion", "collisions", "timeouts"}
    assert cell["episodes"] == 2 and cell["success_rate"] == 1.0 and cell["route_completion"] > 0.95
    rows = list(csv.DictReader(open(out / "episodes.csv")))
    assert [r["weather"] for r in rows] == ["clear_day", "foggy_day"] and all(r["outcome"] == "success" for r in rows)
    assert "New Vehicle" in capsys.readouterr().out
    # AddNoise in the benchmark: a perturbation every 5 s (75 steps at 15 Hz), the first at 5 s. The trace
    # holds the info the agent saw before each step, so step i's noise is at trace index i + 1.
    for path in sorted((out / "episodes").rglob("*.json")):
        trace = json.loads(path.read_text())["trace"]
        noise = np.array(trace["noise"])
        onsets = np.flatnonzero(np.diff(np.concatenate([[0], noise.astype(int)])) == 1) - 1
        assert len(onsets) >= 2 and list(onsets) == [75 * (k + 1) for k in range(len(onsets))], onsets
        # the command and the lane offset the agent drove with, at every step; the expert holds its lane
        offset = np.abs(trace["lane_offset_m"])
        assert len(trace["command"]) == len(offset) == len(noise) and set(trace["command"]) <= {0, 1, 2}
        assert np.median(offset) < 0.3 and offset.max() > 0.05, (np.median(offset), offset.max())
    again = run_benchmark(out, cfg, workers=1, progress=False)
    assert again["episodes_run"] == 0 and again["results"] == run["results"]  # never run twice
    with pytest.raises(BenchmarkError, match="other options"):
        run_benchmark(out, BenchmarkConfig(agent="vtg_gym.expert:ExpertAgent", tasks=cfg.tasks, episodes_per_task=2,
                                           route_length_m=SHORT), workers=1, progress=False)
    # another agent, same seeds: same routes and weathers, different outcomes
    register_agent("constant-test", make_constant, overwrite=True)
    bad = run_benchmark(tmp_path / "const", BenchmarkConfig(agent="test_benchmark:make_constant", tasks=cfg.tasks,
                                                            episodes_per_task=2, route_length_m=SHORT),
                        workers=1, progress=False)
    rows_c = list(csv.DictReader(open(tmp_path / "const" / "episodes.csv")))
    assert [(r["seed"], r["route_length_m"]) for r in rows_c] == [(r["seed"], r["route_length_m"]) for r in rows]
    assert bad["results"]["NewVehicle-Empty"]["success_rate"] < 1.0


def test_cli_errors_and_help(tmp_path, capsys):
    assert main(["--tasks", "Nope", "--out", str(tmp_path)]) == 2
    assert "valid tasks" in capsys.readouterr().err
    assert main(["--agent", "nobody", "--out", str(tmp_path)]) == 2
    assert "registered agents" in capsys.readouterr().err
    # Options the agent rejects fail before anything is written, so the --out stays usable.
    bad = tmp_path / "bad_kwargs"
    assert main(["--agent", "expert", "--agent-kwargs", '{"foo": 1}', "--out", str(bad), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "cannot make agent 'expert'" in err and "unknown key(s) ['foo']" in err
    # A learned agent's unknown option names the options it takes.
    assert main(["--agent", "vtgnet", "--agent-kwargs", '{"foo": 1}', "--out", str(bad), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "unexpected keyword argument 'foo'" in err and "'plan_fusion_s'" in err and "'tracker'" in err
    assert not (bad / "benchmark.json").exists()
    missing = str(tmp_path / "no_such.pt")
    assert main(["--agent", "vtgnet", "--agent-kwargs", json.dumps({"checkpoint": missing}), "--out", str(bad),
                 "--quiet"]) == 2
    assert "no_such.pt" in capsys.readouterr().err and not (bad / "benchmark.json").exists()
    for argv, fragment in ((["--noise-period", "nan"], "--noise-period must be a finite number"),
                           (["--no-noise", "--noise-period", "3"], "no effect with --no-noise"),
                           (["--record-max", "2"], "no effect without --record"),
                           (["--route-length", "100", "nan"], "--route-length MAX must be a finite number")):
        assert main(argv + ["--out", str(bad), "--quiet"]) == 2, argv
        assert fragment in capsys.readouterr().err, argv
    assert not (bad / "benchmark.json").exists()
    with pytest.raises(SystemExit):
        main(["--help"])
    text = capsys.readouterr().out
    for flag in ("--agent", "--tasks", "--episodes-per-task", "--workers", "--seed", "--out"):
        assert flag in text


def test_dynamic_task_with_workers(tmp_path):
    cfg = BenchmarkConfig(agent="expert", tasks=("TrainingConditions-Dynamic",), episodes_per_task=2,
                          route_length_m=SHORT)
    run = run_benchmark(tmp_path, cfg, workers=2, progress=False)
    assert run["results"]["TrainingConditions-Dynamic"]["episodes"] == 2
    assert run["results"]["TrainingConditions-Dynamic"]["success_rate"] == 1.0  # the README: 100% on the grid


@pytest.mark.slow
def test_ctrl_c_mid_run_then_resume_gives_every_episode_once_and_the_same_results(tmp_path):
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    repo = Path(__file__).resolve().parents[1]
    args = ["--agent", "expert", "--tasks", "TrainingConditions-Empty", "NewVehicle-Empty", "--episodes-per-task",
            "3", "--route-length", "60", "80", "--workers", "2", "--quiet"]

    def start(out):
        return subprocess.Popen([sys.executable, "-m", "vtg_gym.benchmark", "--out", str(out)] + args, cwd=repo,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)

    out = tmp_path / "interrupted"
    proc = start(out)
    t0 = time.time()
    while not list(out.glob("episodes/*/ep_*.json")):
        assert proc.poll() is None, proc.communicate()
        assert time.time() - t0 < 300, "no episode finished"
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=120)
    done = sorted(p.name for p in out.glob("episodes/*/ep_*.json"))
    assert proc.returncode != 0 and 1 <= len(done) < 6  # stopped part-way, finished episodes kept
    proc = start(out)
    stdout, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err.decode()
    files = sorted(out.glob("episodes/*/ep_*.json"))
    assert len(files) == 6 and not list(out.glob("episodes/*/.*.tmp"))
    full = tmp_path / "uninterrupted"
    assert main(["--out", str(full)] + args) == 0
    ours = json.loads((out / "results.json").read_text())
    theirs = json.loads((full / "results.json").read_text())
    assert ours == theirs
    rows = lambda d: sorted((r["task"], r["seed"], r["outcome"], r["route_completion"])  # noqa: E731
                            for r in csv.DictReader(open(d / "episodes.csv")))
    assert rows(out) == rows(full) and len(rows(out)) == 6
