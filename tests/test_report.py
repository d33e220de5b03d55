"""python -m vtg_gym.report: a tiny two-agent run gives both agents' rows, a failure on the map, the
episode table with its video link, and clear errors."""

import pytest

from vtg_gym.jobs.recording import RecordConfig
from vtg_gym.benchmark.runner import BenchmarkConfig, run_benchmark
from vtg_gym.report.build import main
from vtg_gym.report.figures import failure_map
from vtg_gym.report.runs import load_runs

SHORT = (60.0, 80.0)


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    task = ("TrainingConditions-Empty",)
    run_benchmark(root / "expert", BenchmarkConfig(agent="expert", tasks=task, episodes_per_task=2,
                                                   route_length_m=SHORT), progress=False)
    record = RecordConfig("failures")
    run_benchmark(root / "left", BenchmarkConfig(agent="file_agents:look_and_steer_left", tasks=task,
                                                 episodes_per_task=2, route_length_m=SHORT), progress=False,
                  record=record)
    return root


def test_the_report_holds_both_agents_their_failures_and_the_videos(two_runs, tmp_path, capsys):
    out = tmp_path / "report"
    assert main([str(two_runs / "expert"), str(two_runs / "left"), "--out", str(out)]) == 0
    assert "4 episodes of 2 runs" in capsys.readouterr().out
    page = (out / "index.html").read_text()
    md = (out / "report.md").read_text()
    for text in (page, md):
        assert "| expert | 100.0 [34, 100]" in md and "expert" in text and "left" in text
        assert "VTGNet (paper, CARLA)" in text
    for name in ("success_by_task.png", "success_by_weather.png", "map_Town01.png"):
        assert f"src='{name}'" in page and (out / name).stat().st_size > 5000
    runs = load_runs([str(two_runs / "expert"), str(two_runs / "left")])
    _, markers = failure_map(runs, "Town01", tmp_path / "map.png")
    assert markers == len(runs[1].failures) == 2 and not runs[0].failures
    assert page.count(">mp4</a>") == 2  # each failure's video, linked relative to the page
    link = page.split("href='")[1].split("'")[0]
    assert (out / link).resolve().is_file()


def test_not_a_run_directory_is_a_clear_error(tmp_path, capsys):
    assert main([str(tmp_path), "--out", str(tmp_path / "r")]) == 2
    assert "is not a benchmark run directory" in capsys.readouterr().err
