"""The command line of ``python -m vtg_gym.collect``."""

from __future__ import annotations

import argparse
import fcntl
import json
import os
import sys
import time
from pathlib import Path

from vtg_gym.collect.plan import CollectConfig
from vtg_gym.jobs.backend import add_backend_arguments, backend_from_args
from vtg_gym.jobs.flags import check_noise_period, check_route_length
from vtg_gym.jobs.pool import interrupt_on_signals
from vtg_gym.jobs.recording import RECORD_CHOICES, RecordConfig
from vtg_gym.strict import json_object, positive_int

DEFAULT_OUT = "data/vtg_driving"
DEFAULT_TAKEOVER_HOLD_S = 1.0


def split_names(values: list[str] | None) -> list[str]:
    """``["a,b", "c"]`` -> ``["a", "b", "c"]``."""
    out: list[str] = []
    for v in values or []:
        out += [x for x in v.split(",") if x]
    return out


def pick(values: list[str], valid: list[str], what: str, flag: str) -> tuple[str, ...]:
    """Validate names (or ``all``) against ``valid``; raise ValueError naming the valid choices."""
    if values == ["all"]:
        return tuple(valid)
    if "all" in values:
        raise ValueError(f"{flag}: 'all' stands alone (it means every {what}); got {values}")
    bad = [v for v in values if v not in valid]
    if bad or not values:
        raise ValueError(f"{flag}: unknown {what} {bad or values}; valid choices are {valid} or 'all'")
    return tuple(dict.fromkeys(values))


def parse_resolution(text: str) -> tuple[int, int]:
    try:
        h, w = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"resolution must look like HxW, e.g. 88x200, got {text!r}") from None
    from vtg_gym.sensors.camera import CameraConfig

    try:  # the camera's own limits, not a second copy of them
        CameraConfig(height=h, width=w)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    return h, w


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m vtg_gym.collect",
        description="Record the privileged expert driving random routes, with AddNoise steering perturbations, "
                    "into an episode store (one atomic .npz per episode). The defaults make a small dataset: "
                    "Town01, car, dynamic traffic, all five weathers, 2 episodes per weather, noise on.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--out", default=DEFAULT_OUT, metavar="DIR", help="dataset directory to write")
    p.add_argument("--episodes-per-weather", type=positive_int, default=2, metavar="N",
                   help="episodes per (town, vehicle, traffic, weather) combination")
    p.add_argument("--towns", nargs="+", default=["Town01"], metavar="TOWN",
                   help="towns to drive in (space- or comma-separated), or 'all'")
    p.add_argument("--vehicles", nargs="+", default=["car"], metavar="VEHICLE",
                   help="vehicles to drive: car, motorcycle, or 'all'")
    p.add_argument("--traffic", nargs="+", default=["dynamic"], metavar="KIND",
                   help="traffic kinds: empty, dynamic, or 'all'")
    p.add_argument("--weathers", nargs="+", default=["all"], metavar="WEATHER",
                   help="weather presets (clear_day clear_sunset foggy_day rainy_day rainy_sunset), or 'all'")
    p.add_argument("--noise", action=argparse.BooleanOptionalAction, default=True,
                   help="add AddNoise steering perturbations (the label stays the expert's un-noised action)")
    p.add_argument("--noise-period", type=float, default=6.0, metavar="S",
                   help="seconds between perturbations (each lasts 0.2-1.0 s)")
    p.add_argument("--resolution", type=parse_resolution, default=(88, 200), metavar="HxW",
                   help="camera image height x width in pixels")
    p.add_argument("--route-length", type=float, nargs=2, default=(200.0, 500.0), metavar=("MIN", "MAX"),
                   help="random route length range in metres")
    p.add_argument("--workers", type=positive_int, default=os.cpu_count() or 1, metavar="N",
                   help="worker processes, one env each (1 runs in this process)")
    add_backend_arguments(p)
    p.add_argument("--seed", type=int, default=0, metavar="S",
                   help="run seed: the same seed and options give the same dataset")
    p.add_argument("--resume", action="store_true",
                   help="continue an interrupted run in --out (same options): record only the missing episodes")
    p.add_argument("--minari-id", default=None, metavar="ID",
                   help="also export the finished dataset to Minari under this dataset id (e.g. vtg/driving-v0)")
    p.add_argument("--minari-dir", default=None, metavar="DIR",
                   help="Minari datasets directory for --minari-id; None: $MINARI_DATASETS_PATH or ~/.minari/datasets")
    p.add_argument("--minari-overwrite", action="store_true",
                   help="with --minari-id: replace a Minari dataset of that id (else an existing id is an error, "
                        "checked before collecting)")
    p.add_argument("--agent", default="expert", metavar="NAME",
                   help="registered agent (or 'module:factory') that drives; it must be privileged or see the camera")
    p.add_argument("--agent-kwargs", type=agent_kwargs_arg, default={}, metavar="JSON",
                   help="keyword arguments of the agent's factory, e.g. '{\"checkpoint\": \"runs/vtgnet/best.pt\"}'")
    p.add_argument("--labeller", default="expert", metavar="NAME",
                   help="agent whose un-noised actions and plans are the labels; when --agent is another agent, "
                        "that agent drives and the labeller labels the states it reaches (DAgger)")
    p.add_argument("--takeover-offset", type=float, default=0.0, metavar="M",
                   help="DAgger: the labeller drives while the agent is more than M metres off its lane centre, or "
                        "while the labeller brakes hard and the agent does not, until back on the lane and no "
                        "longer braking (0: never; the episode ends where the agent fails)")
    p.add_argument("--takeover-hold", type=float, default=None, metavar="S",
                   help="DAgger: seconds back on the lane (within M/4 and 0.1 rad) before the agent drives again "
                        f"(None: {DEFAULT_TAKEOVER_HOLD_S})")
    p.add_argument("--record", choices=RECORD_CHOICES, default="none",
                   help="keep an MP4 of these episodes beside their .npz (episodes/ep_NNNNNN.mp4): front camera "
                        "and chase view with the route, command, speed and perturbation drawn on (extra `video`; "
                        "the data are the same)")
    p.add_argument("--record-max", type=int, default=0, metavar="N",
                   help="with --record: keep at most N videos, the first by episode id (0: no limit)")
    p.add_argument("--semantic", action="store_true",
                   help="also record each image's per-pixel semantic classes (ground kinds, objects, sky, vehicles, "
                        "pedestrians; vtg_gym.render.labels) as the step field 'semantic': auxiliary training targets "
                        "(agents.train --semantic-weight)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def agent_kwargs_arg(text: str) -> dict:
    """``--agent-kwargs``: a JSON object (``vtg_gym.strict.json_object``), as an argparse type."""
    try:
        return json_object(text, "--agent-kwargs")
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def config_from_args(args: argparse.Namespace) -> CollectConfig:
    from vtg_gym.town.spec import available_towns
    from vtg_gym.traffic.kinds import TRAFFIC_KINDS
    from vtg_gym.vehicles.spec import VEHICLES
    from vtg_gym.weather.presets import WEATHERS

    lo, hi = check_route_length(*args.route_length)
    check_noise_period(args.noise_period)
    if args.minari_id is None and (args.minari_dir is not None or args.minari_overwrite):
        raise ValueError("--minari-dir and --minari-overwrite have no effect without --minari-id")
    dagger = args.agent != args.labeller
    if not dagger and (args.takeover_offset or args.takeover_hold is not None):
        raise ValueError(f"--takeover-offset and --takeover-hold are DAgger options: they need --agent to be "
                         f"another agent than the labeller ({args.labeller!r} drives itself here)")
    traffic = split_names(args.traffic)
    return CollectConfig(
        towns=pick(split_names(args.towns), available_towns(), "town", "--towns"),
        vehicles=pick(split_names(args.vehicles), sorted(VEHICLES), "vehicle", "--vehicles"),
        traffic=pick(traffic, sorted(TRAFFIC_KINDS), "traffic kind", "--traffic"),
        weathers=pick(split_names(args.weathers), list(WEATHERS), "weather", "--weathers"),
        episodes_per_weather=args.episodes_per_weather, noise=args.noise, noise_period_s=args.noise_period,
        resolution=tuple(args.resolution), route_length_m=(float(lo), float(hi)), seed=args.seed, agent=args.agent,
        agent_kwargs=dict(args.agent_kwargs), labeller=args.labeller, takeover_offset_m=args.takeover_offset,
        takeover_s=DEFAULT_TAKEOVER_HOLD_S if args.takeover_hold is None else args.takeover_hold, semantic=args.semantic)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        cfg = config_from_args(args)
        from vtg_gym.agent import agent_spec

        for flag, name in (("--agent", cfg.agent), ("--labeller", cfg.labeller)):
            try:
                agent_spec(name)
            except ValueError as e:
                raise ValueError(f"{flag}: {e}") from e
        if cfg.dagger or cfg.agent_kwargs:  # fail here, before anything is written, on options it rejects
            from vtg_gym.agent import check_buildable

            check_buildable(cfg.agent, cfg.agent_kwargs)
        backend = backend_from_args(args)
        record = RecordConfig(args.record, args.record_max)
        if record.enabled:
            from vtg_gym.render.video import mp4_codec

            mp4_codec()
        if args.minari_id:
            from vtg_gym.dataset.minari_export import check_dataset_id

            check_dataset_id(args.minari_id, args.minari_dir, args.minari_overwrite)
    except (ValueError, ImportError, RuntimeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    from vtg_gym.collect.run import CollectError, collect

    interrupt_on_signals()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    lock = open(out / ".collect.lock", "w")
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        print(f"error: another collector is writing {out}", file=sys.stderr)
        return 2
    try:
        result = collect(out, cfg, workers=args.workers, resume=args.resume, progress=not args.quiet,
                         backend=backend, record=record)
    except CollectError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130  # collect() kept the finished episodes and said how to go on
    finally:
        lock.close()
    if args.minari_id:
        from vtg_gym.dataset.minari_export import export_to_minari

        t0 = time.perf_counter()
        try:
            ds = export_to_minari(out, args.minari_id, datasets_dir=args.minari_dir, overwrite=args.minari_overwrite)
        except (ValueError, ImportError) as e:
            print(f"error: Minari export failed (the dataset in {out} is complete): {e}", file=sys.stderr)
            return 2
        print(f"exported {ds.total_episodes} episodes / {ds.total_steps} steps to Minari dataset "
              f"{args.minari_id!r} in {time.perf_counter() - t0:.1f} s")
    print(json.dumps({"frames_per_s": round(result.frames_per_s, 2), "episodes_this_run": result.episodes_run,
                      "frames_this_run": result.frames_run, "wall_s": round(result.wall_s, 2)}))
    return 0
