"""Where the episodes of a collection or a benchmark run: ``local`` (this machine's process pool,
``vtg_gym.jobs.pool``) or ``ray`` (a Ray cluster, ``vtg_gym.jobs.ray_pool``). Both run the same job
function on the same tasks and yield ``(task, result)`` as each finishes, so the same plan and seed
give the same files and results on either."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

BACKENDS = ("local", "ray")


@dataclass(frozen=True)
class Backend:
    """``name``: ``local`` or ``ray``. ``ray_address``: with ``ray``, the cluster to join (``auto``: the
    one ``ray start --head`` runs on this machine; an address such as ``ray://host:10001``), or None to
    start a private local Ray with ``workers`` CPUs for this run. The jobs' setups hold their output
    folder first (``setup[0]``): ``driver_writes`` replaces it on the workers (``vtg_gym.jobs.ray_pool``)."""

    name: str = "local"
    ray_address: str | None = None
    driver_writes: bool = False
    """With ``ray``: the tasks send their files back and this process writes them (no shared file system)."""

    def __post_init__(self) -> None:
        if self.name not in BACKENDS:
            raise ValueError(f"unknown backend {self.name!r}; valid choices are {list(BACKENDS)}")
        if self.ray_address is not None and self.name != "ray":
            raise ValueError(f"--ray-address {self.ray_address!r} needs --backend ray")
        if self.driver_writes and self.name != "ray":
            raise ValueError("--ray-driver-writes needs --backend ray")

    def run(self, job_spec: str, tasks: list[Any], setup: Any, workers: int) -> Iterator[tuple[Any, Any]]:
        """``job_spec`` ("module:function", ``job(task, setup, state) -> (result, state)``) on every task,
        at most ``workers`` at a time."""
        if self.name == "ray":
            from vtg_gym.jobs.ray_pool import run_jobs_ray

            return run_jobs_ray(job_spec, tasks, setup, workers, address=self.ray_address,
                                driver_writes=self.driver_writes)
        from vtg_gym.jobs.pool import run_jobs

        return run_jobs(job_spec, tasks, setup, workers)


LOCAL = Backend()


def add_backend_arguments(parser: Any) -> None:
    """``--backend`` and ``--ray-address`` on a collector or benchmark command line."""
    parser.add_argument("--backend", choices=BACKENDS, default="local",
                        help="where the episodes run: this machine's process pool, or a Ray cluster "
                             "(extra `ray`; same files and results)")
    parser.add_argument("--ray-address", default=None, metavar="ADDR",
                        help="with --backend ray: the cluster to join ('auto': the one `ray start --head` runs "
                             "here); default: start a local Ray with --workers CPUs")
    parser.add_argument("--ray-driver-writes", action="store_true",
                        help="with --backend ray: each task sends the files it wrote back to this process, which "
                             "writes them into --out (a cluster without a shared file system)")


def backend_from_args(args: Any) -> Backend:
    """The ``Backend`` those arguments name; ValueError (or ImportError naming the extra) when unusable."""
    backend = Backend(args.backend, args.ray_address, args.ray_driver_writes)
    if backend.name == "ray":
        from vtg_gym.jobs.ray_pool import _ray

        _ray()
    return backend
