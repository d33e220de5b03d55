"""Every command-line tool fails like a tool: an OS error is one line naming the path, exit code 1."""

import subprocess
import sys
from pathlib import Path

import pytest

from vtg_gym.cli_main import describe_os_error, run_main

RELEASED_VTGNET = Path(__file__).resolve().parents[1] / "agents" / "checkpoints" / "vtgnet.pt"


def test_describe_names_the_reason_and_the_path():
    assert describe_os_error(OSError(28, "No space left on device", "runs/x/last.pt")) == \
        "No space left on device: runs/x/last.pt"
    assert describe_os_error(PermissionError(13, "Permission denied", "a", None, "b")) == "Permission denied: a -> b"


def test_run_main_exits_with_the_code_or_one_line(capsys):
    with pytest.raises(SystemExit) as e:
        run_main(lambda: 3)
    assert e.value.code == 3

    def full():
        raise OSError(28, "No space left on device", "out/episodes/ep_0001.npz")

    with pytest.raises(SystemExit) as e:
        run_main(full)
    assert e.value.code == 1
    assert capsys.readouterr().err == "error: No space left on device: out/episodes/ep_0001.npz\n"


@pytest.mark.parametrize("command", [
    ["vtg_gym.benchmark", "--agent", "expert", "--tasks", "TrainingConditions-Empty", "--episodes-per-task", "1",
     "--quiet", "--out"],
    ["vtg_gym.collect", "--episodes-per-weather", "1", "--weathers", "clear_day", "--quiet", "--out"],
    ["agents.rl.train_sb3", "--timesteps", "8", "--n-envs", "1", "--out"],
    # checked before the predictions (the data need not even exist for the --out to fail first)
    ["agents.evaluate", "--checkpoint", str(RELEASED_VTGNET), "--data", "no_such_data", "--out"],
])
def test_an_output_folder_under_a_file_is_one_clear_line(tmp_path, command):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    out = blocker / "run"
    r = subprocess.run([sys.executable, "-m", *command, str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 1
    assert "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines()[-1] == f"error: Not a directory: {out}"
