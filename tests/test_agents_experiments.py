import re

import numpy as np
import pytest

from agents_helpers import fixture_dataset, scratch_dir, single_thread  # noqa: F401

pytestmark = pytest.mark.usefixtures("single_thread")


def test_bench_training_prints_the_speedup_line(capsys):
    from experiments.bench_training import BenchConfig, run

    run(BenchConfig(input_height=32, input_width=48, width_mult=0.25, rounds=1, batch_size=12, clip_len=6))
    lines = capsys.readouterr().out.strip().splitlines()
    assert re.fullmatch(r"shared-frame speedup: \d+\.\d\dx", lines[-3])
    for mode, line in zip(("shared\\+fast-cpu", "frozen-trunk"), lines[-2:]):
        assert re.fullmatch(rf"{mode} vs shared-frame fp32: \d+\.\d\dx", line), line
    frames = {m.group(1): float(m.group(2)) for m in
              (re.search(r"(shared-frame|per-window):.* (\d+\.\d+) CNN frames per sample", line) for line in lines) if m}
    assert frames["per-window"] == 12.0 and frames["shared-frame"] < 4.0


def test_offline_study_scripts_write_tables_and_figures(capsys):
    from experiments import fig_attention, fig_samples, table2, table3

    out = scratch_dir("study")
    argv = ["--data", fixture_dataset(), "--out", str(out), "--fast", "--max-steps", "3", "--no-progress",
            "--batch-size", "12"]
    table2.main(argv)
    table3.main(argv)
    fig_samples.main(argv)
    fig_attention.main(argv)
    text = (out / "table2.md").read_text()
    for row in ("| CNN-FC |", "| CNN-LSTM |", "| CNNState-FC |", "| VTGNet |", "## Environments", "## Commands"):
        assert row in text
    assert "paper's ordering" in text
    assert "Training data" in (out / "table3.md").read_text()
    import matplotlib.image
    import numpy as np

    for fig in ("fig8_baselines.png", "fig9_environments.png", "fig11_ablations.png", "fig13_attention.png"):
        pixels = matplotlib.image.imread(out / fig)[..., :3]
        # a drawn figure: camera images and plots, not a blank canvas with titles
        assert min(pixels.shape[:2]) > 250 and (pixels < 0.9).mean() > 0.2, fig
    # Fig. 13's data: per category, the number of samples and a mean attention over 12 steps (a softmax)
    rows = [line.split(",") for line in (out / "attention.csv").read_text().splitlines()[1:]]
    assert rows and all(len(r) == 14 and int(r[1]) > 0 for r in rows)
    assert all(abs(sum(map(float, r[2:])) - 1.0) < 2e-3 for r in rows), rows
    assert {r[0] for r in rows} <= {"(a) turning", "(b) lane following"}
    assert np.isfinite([float(v) for r in rows for v in r[2:]]).all()
    # A second run reuses the trained models and cached predictions.
    capsys.readouterr()
    table2.main(argv)
    assert "== training" not in capsys.readouterr().out


def test_lateral_response_bins_the_correction_and_compares_every_model(capsys):
    import numpy as np
    import torch

    from agents.registry import get as get_model
    from agents.train.checkpoint import save_checkpoint
    from agents_helpers import tiny_config
    from experiments.lateral_response import main, response_rows

    x = np.linspace(-2.0, 2.0, 401)
    whole, half = response_rows(x, x), response_rows(0.5 * x, x)
    assert [r[2] for r in whole] == [r[2] for r in half] and sum(r[2] for r in whole) >= len(x)
    assert all(abs(r[4] - 1.0) < 1e-9 and r[3] == 0.0 for r in whole)
    assert all(abs(r[4] - 0.5) < 1e-9 for r in half) and half[-1][3] > half[0][3]

    out = scratch_dir("lateral")
    paths = {}
    for name in ("vtgnet", "frame_planner"):
        torch.manual_seed(0)
        cfg = tiny_config(name)
        paths[name] = save_checkpoint(out / f"{name}.pt", name, cfg, get_model(name).make(cfg).eval())
    models = [f"vt={paths['vtgnet']}", f"fp={paths['frame_planner']}"]
    assert main(["--model", *models, "--data", fixture_dataset(), "--split", "train", "--every", "2"]) == 0
    text = capsys.readouterr().out
    assert "| true abs(x) [m] | n | vt MAE | vt gain | fp MAE | fp gain |" in text
    assert re.search(r"\n\| \d\.\d\d-\d\.\d\d \| \d+ \| \d+\.\d{3} \| -?\d+\.\d\d \| \d+\.\d{3} \| -?\d+\.\d\d \|", text)
    # A held-out dataset: every episode (--split all), thinned by --every like a split.
    from vtg_gym.dataset import Dataset

    n = len(Dataset(fixture_dataset()))
    assert main(["--model", models[0], "--data", fixture_dataset(), "--split", "all", "--every", "1"]) == 0
    assert capsys.readouterr().out.startswith(f"{n} episodes (every episode, every 1)")
    assert main(["--model", models[0], "--data", fixture_dataset(), "--split", "all", "--every", "2"]) == 0
    assert capsys.readouterr().out.startswith(f"{(n + 1) // 2} episodes (every episode, every 2)")
    assert main(["--model", f"fp={paths['frame_planner']}", "--data", fixture_dataset()]) == 2
    assert "at least one windowed trajectory model" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--model", str(paths["vtgnet"]), "--data", fixture_dataset()])
    assert "--model takes NAME=CHECKPOINT" in capsys.readouterr().err


def test_the_paper_ordering_report_says_whether_it_holds():
    from experiments.table2 import ordering_report

    paper = {"VTGNet": 0.4, "CNNState-FC": 0.6, "CNN-LSTM": 0.8, "CNN-FC": 1.0}
    overall = {k: {"e_ad": v, "e_fd": 2 * v} for k, v in paper.items()}
    assert ordering_report(overall).splitlines() == [
        "- e_ad: paper's ordering holds (measured: VTGNet < CNNState-FC < CNN-LSTM < CNN-FC)",
        "- e_fd: paper's ordering holds (measured: VTGNet < CNNState-FC < CNN-LSTM < CNN-FC)"]
    overall["VTGNet"]["e_fd"] = 5.0  # worst on E_fd only
    lines = ordering_report(overall).splitlines()
    assert "e_ad: paper's ordering holds" in lines[0]
    assert lines[1] == "- e_fd: paper's ordering does NOT hold (measured: CNNState-FC < CNN-LSTM < CNN-FC < VTGNet)"


def test_replay_episode_puts_the_experts_plan_beside_the_agents(capsys):
    """expert_plan tracks the expert's own plan: the replay must line both plans up step for step (a
    difference of exactly 0), drive the episode to the benchmark's outcome and write every step."""
    import csv

    from experiments.replay_episode import COLUMNS, main

    out = scratch_dir("replay") / "steps.csv"
    argv = ["--task", "TrainingConditions-Empty", "--index", "1", "--episodes-per-task", "5", "--agent", "expert_plan",
            "--every", "50", "--out", str(out)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "outcome: success (collision: none)" in text
    assert re.search(r"STRAIGHT: +\d+ steps, mean \|agent x - expert x\| at 1.1 s 0.000 m", text)
    rows = list(csv.DictReader(out.open()))
    assert tuple(rows[0]) == COLUMNS and len(rows) > 100
    assert all(r["plan_x_1s"] == r["expert_x_1s"] for r in rows)
    assert sum(int(r["noise"]) for r in rows) > 0  # the benchmark's AddNoise drove with it
    from agents.closed_loop.tracker import TRACKER_GAINS

    gains = TRACKER_GAINS["car"]
    preview = np.array([float(r["plan_v_preview"]) for r in rows])
    integral = np.array([float(r["speed_integral_m"]) for r in rows])
    assert np.all((preview >= 0) & (preview <= gains.max_speed_m_s + 1e-9)) and preview[0] > 0  # it pulls away
    assert np.all(np.abs(integral) <= gains.integral_limit_m) and np.any(integral != 0)
    for bad, message in ((argv[:3] + ["7"] + argv[4:], "--index must be in 0..4 (--episodes-per-task 5), got 7"),
                         (["--task", "Nowhere", "--index", "0"], "unknown task 'Nowhere'; tasks are")):
        with pytest.raises(SystemExit):
            main(bad)
        assert message in capsys.readouterr().err


def test_select_checkpoint_chooses_the_candidate_that_drives(tmp_path, capsys, monkeypatch):
    """Ranked by driving on the validation seed: the candidate that reaches the goal wins whatever its
    name or order, its file is copied, and the benchmark runs are kept (a rerun runs nothing). The
    selection names checkpoints under the home directory as ~/... (no machine paths in results)."""
    import json

    monkeypatch.setenv("HOME", str(tmp_path))

    from experiments.select_checkpoint import main

    good, bad = tmp_path / "good.txt", tmp_path / "bad.txt"
    good.write_text("expert")
    bad.write_text("steer_left")
    runs = tmp_path / "select"
    argv = ["--candidate", f"a_bad={bad}", f"b_good={good}", "--agent", "file_agents:from_file", "--tasks",
            "TrainingConditions-Empty", "--episodes-per-task", "2", "--runs", str(runs), "--copy-best",
            str(tmp_path / "chosen.txt"), "--quiet"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "| b_good (chosen) | 100.0 | 100.0 |" in text and "| a_bad | 0.0 | 0.0 |" in text
    doc = json.loads((runs / "selection.json").read_text())
    assert doc["chosen"] == "b_good" and doc["seed"] == 100 and doc["checkpoint"] == "~/good.txt"
    assert "b_good = ~/good.txt" in text and str(tmp_path) not in (runs / "selection.md").read_text()
    # paired against the first candidate given: b_good passed both episodes a_bad failed
    assert "Against `a_bad` on the same episodes" in text and "| b_good | 2 | 2 | 0 | 0.500 |" in text
    assert doc["paired_against"] == "a_bad" and doc["paired"]["b_good"] == {"episodes": 2, "better": 2, "worse": 0,
                                                                          "p": 0.5}
    assert (tmp_path / "chosen.txt").read_text() == "expert"
    assert main(argv) == 0 and "this run: 0 episodes" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["--candidate", f"x={tmp_path / 'missing.pt'}"])
    assert "checkpoint of candidate 'x' not found" in capsys.readouterr().err
