"""The episodes on Ray: each episode is one Ray task, retried by Ray when its worker dies.

A task runs the same job function as the local pool (``job(task, setup, state) -> (result, state)``);
``state`` (the worker's env, one PyBullet client) stays in the Ray worker process between its tasks,
as it stays in a local worker. Jobs write their own output atomically, so the output folder must be
one that every node reaches (on one machine, any folder; on a cluster, a shared file system), unless
``driver_writes``: then each task runs with a temporary folder of its own worker as its output folder
(``setup[0]``, by the jobs' convention), sends back the files it wrote with its result, and this
process writes them into the real one, atomically, before it hands the result on. A task
whose worker is killed mid-episode is retried up to ``max_retries`` times (Ray's own retries); its
half-written temporary file is never renamed into place, so nothing is duplicated. Ctrl-C cancels the
tasks in flight and keeps the finished ones.
"""

from __future__ import annotations

import os
import sys
import tempfile
from collections import deque
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from vtg_gym.atomic import atomic_write_bytes
from vtg_gym.jobs.pool import WorkerError, import_job

_STATE: dict[str, Any] = {}  # in each Ray worker process: the job's state, kept between tasks


def _ray():
    try:
        import ray
    except ImportError as e:
        raise ImportError('--backend ray needs Ray: pip install "vtg_gym[ray]"') from e
    return ray


def _run_one(job_spec: str, task: Any, setup: Any) -> Any:
    result, _STATE[job_spec] = import_job(job_spec)(task, setup, _STATE.get(job_spec))
    return result


def _run_one_shipping(job_spec: str, task: Any, setup: Any) -> tuple[Any, dict[str, bytes]]:
    """``driver_writes``: the job with a temporary output folder; its result and the files it wrote
    there ({path relative to the folder: bytes})."""
    with tempfile.TemporaryDirectory(prefix="vtg_task_") as tmp:
        result, _STATE[job_spec] = import_job(job_spec)(task, (tmp, *setup[1:]), _STATE.get(job_spec))
        files = {p.relative_to(tmp).as_posix(): p.read_bytes() for p in sorted(Path(tmp).rglob("*")) if p.is_file()}
    return result, files


def write_shipped(root: str | os.PathLike, files: dict[str, bytes]) -> None:
    """Write the files a task shipped under ``root``, each atomically (temporary file, fsync, rename)."""
    for rel, data in files.items():
        path = Path(root) / rel
        if ".." in Path(rel).parts or Path(rel).is_absolute():
            raise WorkerError(f"a task shipped a file outside its output folder: {rel!r}")
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(path, data)


def _worker_env() -> dict[str, str]:
    """Environment of the Ray workers: single-threaded numerics (as the local pool's), and this
    process's import path (so a job defined outside the installed package, e.g. in tests/, imports)."""
    path = [p for p in sys.path if p and os.path.isdir(p)]
    return {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PYTHONPATH": os.pathsep.join(path)}


def init_ray(address: str | None = None, num_cpus: int | None = None) -> None:
    """Start a private local Ray with ``num_cpus`` CPUs (``address`` None), or join the cluster at
    ``address``, with the workers' environment of ``_worker_env``."""
    ray = _ray()
    options: dict[str, Any] = {"runtime_env": {"env_vars": _worker_env()}, "include_dashboard": False,
                               "log_to_driver": False, "configure_logging": False}
    if address is None:
        ray.init(num_cpus=num_cpus, **options)
    else:
        ray.init(address=address, **options)


def run_jobs_ray(job_spec: str, tasks: list[Any], setup: Any, workers: int, address: str | None = None,
                 max_retries: int = 3, driver_writes: bool = False) -> Iterator[tuple[Any, Any]]:
    """Run ``job_spec`` on every task on Ray, at most ``workers`` at a time; yield ``(task, result)`` as
    each finishes. ``address`` None starts a private local Ray with ``workers`` CPUs (shut down after).
    ``driver_writes``: the tasks' files come back to this process, which writes them under ``setup[0]``."""
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    ray = _ray()
    started = False
    if not ray.is_initialized():  # else: the caller's Ray (it keeps it running)
        init_ray(address, workers)
        started = True
    remote = ray.remote(num_cpus=1, max_retries=max_retries)(_run_one_shipping if driver_writes else _run_one)
    setup_ref = ray.put(setup)
    pending = deque(tasks)
    in_flight: dict[Any, Any] = {}
    try:
        while pending or in_flight:
            while pending and len(in_flight) < workers:
                task = pending.popleft()
                in_flight[remote.remote(job_spec, task, setup_ref)] = task
            done, _ = ray.wait(list(in_flight), num_returns=1)
            for ref in done:
                task = in_flight.pop(ref)
                try:
                    result = ray.get(ref)
                except ray.exceptions.RayTaskError as e:
                    raise WorkerError(f"task {task!r} failed on Ray:\n{e}") from None
                except ray.exceptions.RayError as e:  # its worker died more than max_retries times
                    raise WorkerError(f"task {task!r}: its Ray worker died {max_retries + 1} times ({e}); "
                                      "giving up") from None
                if driver_writes:
                    result, files = result
                    write_shipped(setup[0], files)
                yield task, result
    finally:
        for ref in in_flight:
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()
