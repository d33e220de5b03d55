"""``--backend ray``: the same files and results as the local pool, a killed worker's episode retried
once, and clear errors. One local Ray (2 CPUs) serves the whole module."""

import csv
import json
import sys

import pytest
import ray

from vtg_gym.benchmark.runner import BenchmarkConfig, run_benchmark
from vtg_gym.collect.plan import CollectConfig
from vtg_gym.collect.run import collect
from vtg_gym.jobs.backend import Backend

pytestmark = pytest.mark.slow
RAY = Backend("ray")
#: Both ways a Ray run writes: the tasks into the shared output folder, or the driver (no shared file system).
RAYS = pytest.mark.parametrize("backend", [RAY, Backend("ray", driver_writes=True)], ids=["shared", "driver_writes"])


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    from vtg_gym.jobs.ray_pool import init_ray

    init_ray(num_cpus=2)
    yield
    ray.shutdown()


@RAYS
def test_a_collection_on_ray_equals_the_local_one_byte_for_byte(tmp_path, backend):
    cfg = CollectConfig(towns=("Town01",), vehicles=("car",), traffic=("empty",), weathers=("clear_day", "foggy_day"),
                        episodes_per_weather=1, resolution=(24, 48), route_length_m=(60.0, 90.0))
    local, on_ray = tmp_path / "local", tmp_path / "ray"
    collect(local, cfg, workers=2, progress=False)
    result = collect(on_ray, cfg, workers=2, progress=False, backend=backend)
    assert result.episodes_run == 2
    files = sorted(p.relative_to(local) for p in (local / "episodes").rglob("*") if p.is_file())
    assert len(files) == 2 and files == sorted(p.relative_to(on_ray) for p in (on_ray / "episodes").rglob("*")
                                              if p.is_file())
    for f in files:
        assert (local / f).read_bytes() == (on_ray / f).read_bytes(), f


@RAYS
def test_a_benchmark_on_ray_equals_local(tmp_path, backend):
    cfg = BenchmarkConfig(agent="expert", tasks=("NewVehicle-Empty", "TrainingConditions-Empty"), episodes_per_task=2,
                          route_length_m=(60.0, 80.0))
    run_benchmark(tmp_path / "local", cfg, workers=2, progress=False)
    run_benchmark(tmp_path / "ray", cfg, workers=2, progress=False, backend=backend)
    results = [json.loads((tmp_path / d / "results.json").read_text()) for d in ("local", "ray")]
    assert results[0] == results[1] and sum(r["episodes"] for r in results[0].values()) == 4

    def rows(d):
        with open(tmp_path / d / "episodes.csv") as f:
            return sorted(tuple((k, v) for k, v in sorted(r.items()) if k != "wall_s") for r in csv.DictReader(f))

    assert rows("local") == rows("ray")


def test_a_worker_killed_mid_task_has_its_task_retried_once_and_every_task_runs_once(tmp_path):
    from vtg_gym.jobs.ray_pool import run_jobs_ray

    results = sorted(run_jobs_ray("pool_jobs:square_or_die_once", list(range(6)), {"dir": str(tmp_path), "die_on": 3}, 2))
    assert results == [(i, i * i) for i in range(6)]
    attempts = sorted(p.name for p in tmp_path.iterdir())
    assert attempts == sorted([f"attempt_{i}_1" for i in range(6)] + ["attempt_3_2"])


def test_bad_backend_options_and_ray_missing_are_clear(monkeypatch):
    with pytest.raises(ValueError, match=r"unknown backend 'slurm'; valid choices are \['local', 'ray'\]"):
        Backend("slurm")
    with pytest.raises(ValueError, match="--ray-address 'auto' needs --backend ray"):
        Backend("local", "auto")
    with pytest.raises(ValueError, match="--ray-driver-writes needs --backend ray"):
        Backend("local", driver_writes=True)
    from vtg_gym.jobs.pool import WorkerError
    from vtg_gym.jobs.ray_pool import write_shipped

    with pytest.raises(WorkerError, match="outside its output folder"):
        write_shipped("/tmp", {"../escape.txt": b"x"})
    from vtg_gym.benchmark.cli import main

    monkeypatch.setitem(sys.modules, "ray", None)  # as if Ray were not installed
    with pytest.raises(ImportError, match=r'pip install "vtg_gym\[ray\]"'):
        from vtg_gym.jobs.ray_pool import _ray

        _ray()
    assert main(["--agent", "expert", "--backend", "ray", "--episodes-per-task", "1", "--quiet"]) == 2
