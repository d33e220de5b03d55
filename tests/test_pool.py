"""The episode pool (``vtg_gym.collect.pool``, shared by the collector and the benchmark): a worker
killed mid-task has that task re-run exactly once by a fresh worker, and every other task runs once."""

import pytest

from vtg_gym.collect.pool import WorkerError, run_jobs


def test_a_worker_killed_mid_task_has_its_task_rerun_exactly_once(tmp_path, capsys):
    results = list(run_jobs("pool_jobs:square_or_die_once", list(range(6)), {"dir": str(tmp_path), "die_on": 3}, 2))
    assert sorted(results) == [(i, i * i) for i in range(6)]  # each task's result once
    attempts = sorted(p.name for p in tmp_path.iterdir())
    assert attempts == sorted([f"attempt_{i}_1" for i in range(6)] + ["attempt_3_2"])
    err = capsys.readouterr().err
    assert err.count("died (exit code -9); its episode is rerun by a new worker") == 1, err


def test_workers_that_keep_dying_stop_the_run_with_a_clear_error(tmp_path):
    with pytest.raises(WorkerError, match="workers died 3 times"):
        list(run_jobs("pool_jobs:always_die", [1, 2, 3], {}, 2, max_restarts=2))
