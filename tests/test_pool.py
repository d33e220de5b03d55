"""The episode pool (``vtg_gym.jobs.pool``, shared by the collector and the benchmark): a worker
killed mid-task has that task re-run exactly once by a fresh worker, and every other task runs once."""

import pytest

from vtg_gym.jobs.pool import WorkerError, run_all, run_jobs


def test_a_worker_killed_mid_task_has_its_task_rerun_exactly_once(tmp_path, capsys):
    results = list(run_jobs("pool_jobs:square_or_die_once", list(range(6)), {"dir": str(tmp_path), "die_on": 3}, 2))
    assert sorted(results) == [(i, i * i) for i in range(6)]  # each task's result once
    attempts = sorted(p.name for p in tmp_path.iterdir())
    assert attempts == sorted([f"attempt_{i}_1" for i in range(6)] + ["attempt_3_2"])
    err = capsys.readouterr().err
    assert err.count("died (exit code -9); its episode is rerun by a new worker") == 1, err


@pytest.mark.timeout(180)
def test_a_killed_worker_never_deadlocks_the_others(tmp_path):
    """A worker SIGKILLed just after sending a result used to be able to die holding a shared result
    queue's write lock, and every other worker's results then never arrived (3 of 30 runs hung here
    under load). Now each worker has its own pipe: 20 runs, each finishing every task once."""
    for run in range(20):
        d = tmp_path / str(run)
        d.mkdir()
        results = sorted(run_jobs("pool_jobs:square_or_die_once", list(range(6)), {"dir": str(d), "die_on": 1}, 2))
        assert results == [(i, i * i) for i in range(6)]


def test_workers_that_keep_dying_stop_the_run_with_a_clear_error(tmp_path):
    with pytest.raises(WorkerError, match="workers died 3 times"):
        list(run_jobs("pool_jobs:always_die", [1, 2, 3], {}, 2, max_restarts=2))


class _Bar:
    def __init__(self):
        self.n, self.postfix, self.closed = 0, None, False

    def update(self, k):
        self.n += k

    def set_postfix(self, **kw):
        self.postfix = kw

    def close(self):
        self.closed = True


def test_run_all_hands_over_each_result_and_stops_on_ctrl_c_keeping_what_finished(tmp_path):
    got = []

    def keep(task, result):
        got.append((task, result))
        return {"last": result}

    bar = _Bar()
    setup = {"dir": str(tmp_path), "die_on": -1}
    assert run_all("pool_jobs:square_or_die_once", [1, 2, 3], setup, 1, keep, bar) is False
    assert got == [(1, 1), (2, 4), (3, 9)] and bar.n == 3 and bar.postfix == {"last": 9} and bar.closed

    got.clear()

    def ctrl_c_on_the_second(task, result):
        if got:
            raise KeyboardInterrupt
        got.append((task, result))

    bar = _Bar()
    assert run_all("pool_jobs:square_or_die_once", [4, 5, 6], setup, 1, ctrl_c_on_the_second, bar) is True
    assert got == [(4, 16)] and bar.n == 1 and bar.closed
