"""The Quickstart's main job (``make demo`` = ``python -m vtg_gym.tools.demo``) runs end to end and its
outputs say what the README says: a dataset, a trained VTGNet with open-loop metrics, the expert at
100% on every benchmark task, pictures. Rerunning it resumes instead of redoing."""

import json
import subprocess
import sys

import pytest


@pytest.mark.slow
def test_demo_runs_end_to_end_and_resumes(tmp_path):
    out = tmp_path / "demo"
    cmd = [sys.executable, "-m", "vtg_gym.tools.demo", "--out", str(out), "--workers", "2"]
    first = subprocess.run(cmd, capture_output=True, text=True, timeout=1200)
    assert first.returncode == 0, first.stdout[-3000:] + first.stderr[-3000:]
    assert "demo finished" in first.stdout
    from vtg_gym.dataset import load

    data = load(out / "data")
    assert len(data) == 5 and all(ep.attrs["outcome"] == "success" for ep in data)  # one per weather
    assert (out / "vtgnet" / "best.pt").exists()
    metrics = (out / "vtgnet" / "eval" / "metrics.md").read_text()
    assert "E_ad (m)" in metrics and "### weather" in metrics
    results = json.loads((out / "benchmark" / "results.json").read_text())
    assert len(results) == 6 and all(r["success_rate"] == 1.0 for r in results.values()), results
    assert len(list((out / "pictures").rglob("*.png"))) >= 4
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=1200)
    assert again.returncode == 0, again.stderr[-3000:]
    assert "already finished" in again.stdout  # training resumed from its finished run, not redone
