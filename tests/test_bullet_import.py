"""vtg_gym.bullet imports PyBullet without its build-time banner and leaves stderr working after it."""

import subprocess
import sys


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)


def test_the_suites_import_of_pybullet_prints_no_banner_and_stderr_works_after_it():
    plain = _run("import pybullet")
    assert "pybullet build time" in plain.stderr  # what the suite's import hides
    quiet = _run("import sys; from vtg_gym.bullet import pybullet as p; c = p.connect(p.DIRECT); "
                 "print('err after', file=sys.stderr); import os; os.write(2, b'fd 2 after\\n'); print(c)")
    assert "pybullet build time" not in quiet.stderr, quiet.stderr
    assert "err after" in quiet.stderr and "fd 2 after" in quiet.stderr and quiet.stdout.strip() == "0", quiet


def test_an_env_made_through_gymnasium_prints_no_banner():
    out = _run("import gymnasium as gym, vtg_gym; env = gym.make('vtg_gym/Drive-v0', observation='state'); "
               "env.reset(seed=0); env.close()")
    assert "pybullet build time" not in out.stderr, out.stderr
