"""experiments/table4_pipeline.sh: every stage it lists exists, and an unknown stage is refused before any
stage runs (nothing is collected or trained here)."""

import re
import subprocess
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "experiments" / "table4_pipeline.sh"


def _stages() -> list[str]:
    text = SCRIPT.read_text()
    body = re.search(r"^ALL=\((.*?)\)", text, re.S | re.M).group(1)
    return body.split()


def test_every_listed_stage_is_defined_and_an_unknown_one_is_refused_before_anything_runs(tmp_path):
    stages = _stages()
    assert {"dagger_vtg2", "vtgnet_ft", "select_ft", "release", "table4"} <= set(stages)
    text = SCRIPT.read_text()
    for s in stages:
        assert re.search(rf"^stage_{s}\(\) {{", text, re.M), s
    runs = tmp_path / "runs"
    res = subprocess.run(["bash", str(SCRIPT), *stages, "no_such_stage"], env={"RUNS": str(runs), "PATH": "/usr/bin:/bin"},
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 2, res.stderr
    assert "unknown stage no_such_stage" in res.stderr and "vtgnet_ft" in res.stderr
    assert not (runs / "times.txt").exists() and not any((runs / "done").iterdir())  # nothing ran
