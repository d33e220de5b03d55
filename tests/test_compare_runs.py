"""experiments.compare_runs: two benchmark runs of one seed, compared episode by episode."""

from __future__ import annotations

import csv

import pytest

from experiments.compare_runs import main


def write_run(path, outcomes, seeds=None, weathers=None):
    """A run directory whose episodes.csv holds ``outcomes``: {(task, index): success}."""
    path.mkdir(parents=True)
    with open(path / "episodes.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["task", "index", "seed", "weather", "outcome", "success"])
        w.writeheader()
        for (task, index), ok in outcomes.items():
            seed = (seeds or {}).get((task, index), 1000 + index)
            weather = (weathers or {}).get((task, index), "clear_day")
            w.writerow({"task": task, "index": index, "seed": seed, "weather": weather,
                        "outcome": "success" if ok else "timeout", "success": ok})
    return path


def test_compare_runs_pairs_episodes_by_task_and_overall(tmp_path, capsys):
    """Per task and over all: both success rates, the episodes each way round, the sign test's p; the
    tables go to --out too; runs of another seed, a directory without episodes.csv and a lone run are
    refused by name."""
    empty, dyn = "TrainingConditions-Empty", "TrainingConditions-Dynamic"
    ref = {(empty, i): i < 2 for i in range(4)} | {(dyn, i): False for i in range(4)}
    new = {(empty, i): i in (1, 2, 3) for i in range(4)} | {(dyn, i): i < 3 for i in range(4)}
    a, b = write_run(tmp_path / "a", ref), write_run(tmp_path / "b", new)
    out = tmp_path / "cmp" / "comparison.md"
    assert main(["--run", f"old={a}", f"new={b}", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    # Empty: old 0,1 pass; new 1,2,3: better 2 (2, 3), worse 1 (0), p = 1.0. Dynamic: better 3, p = 0.25
    assert "| TrainingConditions-Empty | 4 | 50.0 | 75.0 | 2 | 1 | 1.000 |" in text
    assert "| TrainingConditions-Dynamic | 4 | 0.0 | 75.0 | 3 | 0 | 0.250 |" in text
    assert "| **all** | 8 | 25.0 | 75.0 | 5 | 1 | 0.219 |" in text
    assert out.read_text() in text + "\n"

    assert "Only the" not in text
    partial = write_run(tmp_path / "partial", {k: v for k, v in new.items() if k[0] == empty})
    assert main(["--run", f"old={a}", f"part={partial}"]) == 0
    text = capsys.readouterr().out
    assert "| **all** | 4 | 50.0 | 75.0 | 2 | 1 | 1.000 |" in text
    assert "Only the 4 episodes both drove are compared: old has 8, part 4." in text

    other_seed = write_run(tmp_path / "c", new, seeds={(dyn, 2): 77})
    assert main(["--run", f"old={a}", f"c={other_seed}"]) == 2
    assert "drove another episode as TrainingConditions-Dynamic #2 (episode seed 77" in capsys.readouterr().err
    # the same seeds, fewer episodes per task: episode 1 drives in the second weather, not the first
    fewer = write_run(tmp_path / "fewer", new, weathers={(empty, 1): "clear_sunset"})
    assert main(["--run", f"old={a}", f"fewer={fewer}"]) == 2
    assert ("drove TrainingConditions-Empty #1 in another weather (clear_sunset, the reference's clear_day)"
            in capsys.readouterr().err)
    (tmp_path / "nothing").mkdir()
    assert main(["--run", f"old={a}", f"x={tmp_path / 'nothing'}"]) == 2
    assert "holds no episodes.csv" in capsys.readouterr().err
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "episodes.csv").write_text("foo,bar\n1,2\n")
    assert main(["--run", f"old={a}", f"x={tmp_path / 'foreign'}"]) == 2
    assert "lacks the column(s) ['task', 'index', 'success']" in capsys.readouterr().err
    (tmp_path / "foreign" / "episodes.csv").write_text("task,index,success\n")
    assert main(["--run", f"old={a}", f"x={tmp_path / 'foreign'}"]) == 2
    assert "holds no episodes" in capsys.readouterr().err
    for argv, message in ((["--run", f"old={a}"], "needs a reference and at least one run"),
                          (["--run", f"old={a}", f"old={b}"], "run names must differ"),
                          (["--run", str(a), f"new={b}"], "--run takes NAME=DIR")):
        with pytest.raises(SystemExit):
            main(argv)
        assert message in capsys.readouterr().err
