"""A small process pool for episodes: one env (one PyBullet client) per worker, results as they finish.

``run_jobs(job, tasks, setup, workers)`` yields ``(task, result)`` for every task, running
``job(task, setup, state) -> (result, state)`` in ``workers`` processes started with the ``spawn``
context (no forked PyBullet clients; ``OMP_NUM_THREADS=1`` in each). ``state`` is the worker's own
cache (e.g. its env), kept between tasks. The job writes its own output atomically, so:

* Ctrl-C (SIGINT) in the parent stops the workers and loses only the tasks in progress;
* a worker that dies (e.g. SIGKILL) has its task handed to a fresh worker;
* workers die with the parent (Linux ``PR_SET_PDEATHSIG``, plus a parent-pid check), so a killed
  collector leaves no orphan writing into its directory.

With ``workers=1`` the jobs run in this process (no pool), with the same results.
"""

from __future__ import annotations

import ctypes
import importlib
import multiprocessing as mp
import multiprocessing.connection
import os
import pickle
import queue
import signal
import sys
import traceback
from collections import deque
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

Job = Callable[[Any, Any, Any], tuple[Any, Any]]


class WorkerError(RuntimeError):
    """A job raised in a worker; the message holds the worker's traceback."""


def import_job(spec: str) -> Job:
    module, _, attr = spec.partition(":")
    return getattr(importlib.import_module(module), attr)


def interrupt_on_signals() -> None:
    """Make SIGTERM and SIGINT raise KeyboardInterrupt in this (parent) process, even when it was
    started in the background (where SIGINT is ignored), so a run stops the way Ctrl-C stops it."""

    def _raise(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, _raise)
    signal.signal(signal.SIGINT, signal.default_int_handler)


def _die_with_parent() -> None:
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL("libc.so.6", use_errno=True)
            libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except OSError:
            pass


def _worker_main(wid: int, job_spec: str, setup: Any, inbox, outbox, parent_pid: int) -> None:
    _die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides what Ctrl-C means
    job = import_job(job_spec)
    state = None
    while True:
        try:
            item = inbox.get(timeout=2.0)
        except queue.Empty:
            if os.getppid() != parent_pid:
                return
            continue
        if item is None:
            break
        key, task = item
        try:
            result, state = job(task, setup, state)
            outbox.send(("done", wid, key, result))
        except Exception:  # reported to the parent, which stops the run
            outbox.send(("error", wid, key, traceback.format_exc()))
    if state is not None and hasattr(state, "close"):
        state.close()


@contextmanager
def _single_threaded_children():
    old = {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    os.environ.update(OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def run_jobs(job_spec: str, tasks: list[Any], setup: Any, workers: int, max_restarts: int | None = None
             ) -> Iterator[tuple[Any, Any]]:
    """Run ``job_spec`` ("module:function") on every task; yield ``(task, result)`` as each finishes."""
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if workers == 1 or len(tasks) <= 1:
        job, state = import_job(job_spec), None
        try:
            for task in tasks:
                result, state = job(task, setup, state)
                yield task, result
        finally:
            if state is not None and hasattr(state, "close"):
                state.close()
        return
    yield from _run_pool(job_spec, tasks, setup, min(workers, len(tasks)),
                         3 * workers if max_restarts is None else max_restarts)


def _run_pool(job_spec: str, tasks: list[Any], setup: Any, workers: int, max_restarts: int):
    # Each worker sends its results on its own pipe, synchronously: a worker killed mid-send can only
    # break its own pipe. (One shared Queue deadlocks: a worker killed while its feeder thread holds
    # the queue's write lock blocks every other worker's results for good.)
    ctx = mp.get_context("spawn")
    pending = deque(enumerate(tasks))
    procs: dict[int, Any] = {}
    inboxes: dict[int, Any] = {}
    results: dict[int, Any] = {}  # wid -> the read end of its result pipe
    busy: dict[int, tuple[int, Any]] = {}
    restarts = 0
    next_wid = 0

    def start_worker() -> int:
        nonlocal next_wid
        wid, next_wid = next_wid, next_wid + 1
        inboxes[wid] = ctx.Queue()
        reader, writer = ctx.Pipe(duplex=False)
        with _single_threaded_children():
            procs[wid] = ctx.Process(target=_worker_main, args=(wid, job_spec, setup, inboxes[wid], writer, os.getpid()),
                                     daemon=True, name=f"vtg-worker-{wid}")
            procs[wid].start()
        writer.close()  # the worker holds the write end: its death ends the pipe
        results[wid] = reader
        return wid

    def feed(wid: int) -> None:
        if pending:
            key, task = pending.popleft()
            busy[wid] = (key, task)
            inboxes[wid].put((key, task))

    def replace_dead() -> None:
        nonlocal restarts
        for wid in list(busy):
            if procs[wid].is_alive():
                continue
            procs[wid].join(timeout=1.0)
            code = procs[wid].exitcode
            pending.appendleft(busy.pop(wid))  # killed mid-task: hand its task to a new worker
            procs.pop(wid)
            conn = results.pop(wid, None)
            if conn is not None:
                conn.close()
            restarts += 1
            if restarts > max_restarts:
                raise WorkerError(f"workers died {restarts} times (last exit code {code}); giving up")
            print(f"[vtg_gym] worker {wid} died (exit code {code}); its episode is rerun by a new worker",
                  file=sys.stderr)
            feed(start_worker())

    try:
        for _ in range(workers):
            feed(start_worker())
        while busy:
            by_conn = {conn: wid for wid, conn in results.items()}
            ready = mp.connection.wait(list(by_conn), timeout=1.0)
            for conn in ready:
                wid = by_conn[conn]
                try:
                    kind, _, key, payload = conn.recv()
                except (EOFError, OSError, pickle.UnpicklingError):
                    results.pop(wid).close()  # it died (maybe mid-send): replace_dead hands its task on
                    continue
                if kind == "error":
                    raise WorkerError(f"task {tasks[key]!r} failed in worker {wid}:\n{payload}")
                _, task = busy.pop(wid)
                feed(wid)
                yield task, payload
            replace_dead()
    finally:
        for wid, proc in procs.items():
            if proc.is_alive():
                try:
                    inboxes[wid].put(None)
                except (OSError, ValueError):
                    pass
        for wid, proc in procs.items():
            if wid in busy:
                proc.terminate()  # interrupted: its episode in progress is lost, nothing else
            proc.join(timeout=5.0)
            if proc.is_alive():
                proc.kill()
                proc.join(timeout=2.0)
        for conn in results.values():
            conn.close()


def run_all(job_spec: str, tasks: list[Any], setup: Any, workers: int,
            on_result: Callable[[Any, Any], dict[str, Any] | None], bar: Any = None, backend: Any = None) -> bool:
    """Run every task (on ``backend``, a ``vtg_gym.jobs.backend.Backend``; None: this machine); hand each finished ``(task, result)`` to ``on_result`` as it arrives (its return
    value, if any, becomes the bar's postfix) and advance ``bar``. Returns whether Ctrl-C (or SIGTERM,
    with ``interrupt_on_signals``) stopped it: the tasks handed over are kept either way. Both callers
    then write what finished and re-raise ``KeyboardInterrupt``, so a stopped run stops its caller too."""
    try:
        results = (run_jobs(job_spec, tasks, setup, workers) if backend is None
                   else backend.run(job_spec, tasks, setup, workers))
        for task, result in results:
            postfix = on_result(task, result)
            if bar is not None:
                bar.update(1)
                if postfix:
                    bar.set_postfix(**postfix)
    except KeyboardInterrupt:
        return True
    finally:
        if bar is not None:
            bar.close()
    return False
