"""Jobs for tests of ``vtg_gym.jobs.pool`` (importable by spawned workers: tests/ is on their path)."""

import os
import signal
from pathlib import Path


def square_or_die_once(task, setup, state):
    """``task`` squared; the first attempt at ``setup["die_on"]`` SIGKILLs its own worker. Every attempt
    leaves a file ``attempt_<task>_<n>`` in ``setup["dir"]``."""
    d = Path(setup["dir"])
    n = len(list(d.glob(f"attempt_{task}_*"))) + 1
    (d / f"attempt_{task}_{n}").touch()
    if task == setup["die_on"] and n == 1:
        os.kill(os.getpid(), signal.SIGKILL)
    return task * task, state


def always_die(task, setup, state):
    os.kill(os.getpid(), signal.SIGKILL)
