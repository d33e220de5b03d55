"""experiments/table4.py on a tiny run: the table in the paper's layout, the paper's rows, the copies."""

import json
import shutil

import pytest

from experiments.table4 import COLUMNS, PAPER_TABLE4, main


def test_table4_on_a_tiny_expert_run(tmp_path, capsys):
    out, runs = tmp_path / "table4", tmp_path / "runs"
    rc = main(["--agents", "expert", "--episodes-per-task", "1", "--workers", "1", "--runs", str(runs),
               "--out", str(out), "--quiet"])
    assert rc == 0
    text = (out / "table4.md").read_text()
    res = json.loads((out / "expert" / "results.json").read_text())
    assert sorted(res) == sorted(COLUMNS)
    assert (out / "expert" / "episodes.csv").read_text().count("\n") == 1 + len(COLUMNS)
    row = next(line for line in text.splitlines() if line.startswith("| expert |"))
    cells = [c.strip() for c in row.strip("|").split("|")][1:]
    assert cells == [f"{100 * res[t]['success_rate']:.1f} [{100 * res[t]['ci95'][0]:.0f}, "
                     f"{100 * res[t]['ci95'][1]:.0f}]" for t in COLUMNS]
    for name, values in PAPER_TABLE4.items():
        assert f"| *{name} (paper, CARLA)* | " + " | ".join(f"*{v:.1f}*" for v in values) in text
    assert "expert: no earlier row in" in capsys.readouterr().out
    # a rerun finds every episode done, writes the same table, and pairs the row with the one it replaces
    assert main(["--agents", "expert", "--episodes-per-task", "1", "--workers", "1", "--runs", str(runs),
                 "--out", str(out), "--quiet"]) == 0
    said = capsys.readouterr().out
    assert "## expert now against expert before (the same episodes)" in said
    assert "| **all** | 6 | 100.0 | 100.0 | 0 | 0 | 1.000 |" in said
    assert (out / "table4.md").read_text().split("Wall time")[0] == text.split("Wall time")[0]
    run = json.loads((out / "expert" / "run.json").read_text())  # the rerun ran nothing; the total stays
    assert run["wall_s_this_invocation"] == 0.0 and run["wall_s_total"] > 0
    assert run["agent_arguments"] == {"config": None}  # the expert's defaults, recorded beside the benchmark's
    assert float((runs / "expert" / "wall_s_total.txt").read_text()) == run["wall_s_total"]


def test_a_row_of_other_episodes_is_not_compared(tmp_path):
    """The row being replaced drove another seed's episodes: said, not paired, not an error."""
    from experiments.table4 import against_previous

    for name, seed in (("before", 1), ("now", 2)):
        (tmp_path / name).mkdir()
        (tmp_path / name / "episodes.csv").write_text(f"task,index,seed,success\nNewVehicle-Empty,0,{seed},True\n")
    line = against_previous(tmp_path / "before", tmp_path / "now", "vtgnet")
    assert line.startswith("vtgnet: not compared with the row it replaces (") and "episode seed 2" in line


def test_bad_checkpoint_option(capsys):
    assert main(["--checkpoint", "vtgnet"]) == 2
    assert "NAME=PATH" in capsys.readouterr().err


@pytest.mark.parametrize("argv, fragment", [
    (["--agents", "expert", "bogus"], "unknown agent 'bogus'"),
    (["--agents", "expert", "vtgnet", "--checkpoint", "vtgnet=no_such.pt"], "no checkpoint at no_such.pt"),
    (["--agents", "expert", "--checkpoint", "vtgnet=x.pt"], "'vtgnet' is not one of --agents"),
    (["--agents", "expert", "--checkpoint", "expert=x.pt"], "unknown key(s) ['checkpoint']"),
])
def test_every_row_is_checked_before_the_first_runs(argv, fragment, tmp_path, capsys):
    """A bad later row fails at once, not after the earlier rows' grids; nothing is written."""
    runs, out = tmp_path / "runs", tmp_path / "out"
    assert main([*argv, "--episodes-per-task", "1", "--runs", str(runs), "--out", str(out), "--quiet"]) == 2
    assert fragment in capsys.readouterr().err
    assert not runs.exists() and not out.exists()


def test_out_that_is_a_file_and_zero_workers_are_refused(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert main(["--agents", "expert", "--runs", str(tmp_path / "runs"), "--out", str(blocker)]) == 2
    assert "is a file" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--agents", "expert", "--workers", "0"])
    assert "must be >= 1" in capsys.readouterr().err


def test_keep_holds_the_earlier_rows_in_their_place_and_refuses_another_episode_count(tmp_path):
    out, runs = tmp_path / "table4", tmp_path / "runs"
    args = ["--episodes-per-task", "1", "--workers", "1", "--runs", str(runs), "--out", str(out), "--quiet"]
    assert main(["--agents", "expert", *args]) == 0
    # an earlier row whose model this machine lacks: only its committed results are left, above the expert
    shutil.copytree(out / "expert", out / "old_row")
    text = (out / "table4.md").read_text()
    expert_row = next(line for line in text.splitlines() if line.startswith("| expert |"))
    (out / "table4.md").write_text(text.replace(expert_row, expert_row.replace("| expert |", "| old_row |")
                                                + "\n" + expert_row, 1))
    assert main(["--agents", "expert", "--keep", *args]) == 0
    rows = [line.split("|")[1].strip() for line in (out / "table4.md").read_text().splitlines()
            if line.startswith(("| old_row |", "| expert |"))]
    assert rows[:2] == ["old_row", "expert"]  # the grid, in the table's order
    assert "old_row kept" in (out / "table4.md").read_text()
    # without --keep the table holds only what ran
    assert main(["--agents", "expert", *args]) == 0
    assert "| old_row |" not in (out / "table4.md").read_text()
    # a kept row of another episode count would mix two grids in one table
    (out / "table4.md").write_text(text.replace(expert_row, expert_row.replace("| expert |", "| old_row |")
                                                + "\n" + expert_row, 1))
    run = json.loads((out / "old_row" / "run.json").read_text())
    run["benchmark"]["episodes_per_task"] = 60
    (out / "old_row" / "run.json").write_text(json.dumps(run))
    assert main(["--agents", "expert", "--keep", *args]) == 2
