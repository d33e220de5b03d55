"""experiments/table4.py on a tiny run: the table in the paper's layout, the paper's rows, the copies."""

import json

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
    # a rerun finds every episode done and writes the same table
    assert main(["--agents", "expert", "--episodes-per-task", "1", "--workers", "1", "--runs", str(runs),
                 "--out", str(out), "--quiet"]) == 0
    assert (out / "table4.md").read_text().split("Wall time")[0] == text.split("Wall time")[0]


def test_bad_checkpoint_option(capsys):
    assert main(["--checkpoint", "vtgnet"]) == 2
    assert "NAME=PATH" in capsys.readouterr().err
