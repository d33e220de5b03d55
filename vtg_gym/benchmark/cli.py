"""The command line of ``python -m vtg_gym.benchmark``."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

from vtg_gym.jobs.flags import check_noise_period, check_route_length
from vtg_gym.jobs.recording import RECORD_CHOICES, RecordConfig
from vtg_gym.benchmark.tasks import TASK_ALIASES, TASKS, parse_tasks
from vtg_gym.jobs.backend import add_backend_arguments, backend_from_args
from vtg_gym.jobs.pool import interrupt_on_signals
from vtg_gym.strict import json_object, positive_int
from vtg_gym.wrappers.add_noise import NoiseConfig

NOISE_PERIOD_S = NoiseConfig.benchmark().period_s  # the AddNoise benchmark's period (paper section V-A)


def build_parser() -> argparse.ArgumentParser:
    from vtg_gym.agent import available_agents

    p = argparse.ArgumentParser(
        prog="python -m vtg_gym.benchmark",
        description="Run the AddNoise closed-loop benchmark (paper Table IV): steering noise every 5 s lasting "
                    "0.2-1.0 s; success = goal within 2 m before the time limit (route at 15 km/h + 20 s) with no "
                    "collision. Reruns into the same --out skip finished episodes.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--agent", default="expert", metavar="NAME",
                   help=f"registered agent {available_agents()} or 'package.module:factory'")
    p.add_argument("--agent-kwargs", default="{}", metavar="JSON",
                   help="keyword arguments for the agent's factory, as a JSON object (e.g. a checkpoint path)")
    p.add_argument("--tasks", nargs="+", default=["all"], metavar="TASK",
                   help=f"tasks {list(TASKS)}, or {sorted(TASK_ALIASES)}")
    p.add_argument("--episodes-per-task", type=positive_int, default=60, metavar="N",
                   help="episodes per task, spread over the five weathers in order, as evenly as N allows (episode i "
                        "drives weather i*5//N; paper: 60 = 12 per weather; fewer than 5 leave weathers out)")
    p.add_argument("--workers", type=positive_int, default=os.cpu_count() or 1, metavar="N",
                   help="worker processes, one env each (1 runs in this process)")
    add_backend_arguments(p)
    p.add_argument("--seed", type=int, default=0, metavar="S",
                   help="fixes every episode's route, traffic and noise, identically for every agent")
    p.add_argument("--out", default=None, metavar="DIR", help="output directory; None: runs/benchmark/<agent>")
    p.add_argument("--noise-period", type=float, default=None, metavar="S",
                   help=f"seconds between steering perturbations (None: the benchmark's {NOISE_PERIOD_S} s)")
    p.add_argument("--no-noise", action="store_true", help="disable AddNoise (a noise-free sanity run)")
    p.add_argument("--route-length", type=float, nargs=2, default=None, metavar=("MIN", "MAX"),
                   help="route length range in metres; None: the env's 200 500")
    p.add_argument("--record", choices=RECORD_CHOICES, default="none",
                   help="keep an MP4 of these episodes next to their JSON: front camera and chase view with "
                        "the route, command, speed and perturbation drawn on (extra `video`; results unchanged)")
    p.add_argument("--record-max", type=int, default=0, metavar="N",
                   help="with --record: keep at most N videos, the first in episode order (0: no limit)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from vtg_gym.agent import agent_spec
    from vtg_gym.benchmark.runner import BenchmarkConfig, BenchmarkError, run_benchmark
    try:
        kwargs = json_object(args.agent_kwargs, "--agent-kwargs")
        names = [x for v in args.tasks for x in v.split(",") if x]
        tasks = parse_tasks(names)
        if args.no_noise and args.noise_period is not None:
            raise ValueError(f"--noise-period {args.noise_period} has no effect with --no-noise; give one of them")
        noise_period = NOISE_PERIOD_S if args.noise_period is None else args.noise_period
        check_noise_period(noise_period)
        if args.route_length:
            check_route_length(*args.route_length)
        agent_spec(args.agent)
        backend = backend_from_args(args)
        record = RecordConfig(args.record, args.record_max)
        if record.enabled:
            from vtg_gym.render.video import mp4_codec

            mp4_codec()
    except (ValueError, ImportError, RuntimeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    cfg = BenchmarkConfig(agent=args.agent, agent_kwargs=kwargs, tasks=tuple(tasks),
                          episodes_per_task=args.episodes_per_task, seed=args.seed,
                          noise_period_s=noise_period, noise_enabled=not args.no_noise,
                          route_length_m=tuple(args.route_length) if args.route_length else None)
    out = args.out or os.path.join("runs", "benchmark", args.agent.replace(":", "_").replace("/", "_"))
    interrupt_on_signals()
    t0 = time.perf_counter()
    try:
        run = run_benchmark(out, cfg, workers=args.workers, progress=not args.quiet, backend=backend, record=record)
    except BenchmarkError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    print(json.dumps({"wall_s": round(time.perf_counter() - t0, 1), "episodes_run": run["episodes_run"]}))
    return 0
