"""Running the benchmark: one job per episode, results written atomically, aggregated at the end.

Layout of ``--out``::

    OUT/benchmark.json                   the run's options (agent, seed, episodes, noise...)
    OUT/episodes/<task>/ep_0007.json     one finished episode (written atomically), with its per-step
                                         ``trace``: time, route progress, speed, noise flag, the command
                                         (0 left, 1 right, 2 straight), the lane offset [m, left
                                         positive] and what the agent reports by ``signals()``
                                         (e.g. VTGNet's uncertainty)
    OUT/results.json                     per-task aggregates (see ``metrics.aggregate``)
    OUT/episodes.csv                     one row per finished episode

A rerun with the same options skips every episode whose file exists: a finished episode is never
run twice. A rerun with other options into the same directory is refused.
"""

from __future__ import annotations

import csv
import json
import sys
import time
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

from vtg_gym.atomic import atomic_open
from vtg_gym.agent import Agent, EpisodeDescription, agent_spec, check_buildable, make_agent, needs_privileged
from vtg_gym.benchmark.metrics import aggregate, format_table
from vtg_gym.jobs.recording import EpisodeRecorder, RecordConfig
from vtg_gym.benchmark.tasks import TASKS, BenchmarkEpisode, task_episodes
from vtg_gym.jobs.envs import EnvCache
from vtg_gym.jobs.backend import LOCAL, Backend
from vtg_gym.jobs.pool import run_all
from vtg_gym.progress import progress_bar
from vtg_gym.wrappers.add_noise import NoiseConfig

JOB = "vtg_gym.benchmark.runner:run_episode"
#: Env options a task fixes; an agent's ``env_options`` may not change them.
TASK_KEYS = ("town", "vehicle", "traffic", "weather", "route_length_m")
CSV_FIELDS = ("task", "index", "seed", "town", "vehicle", "traffic", "weather", "outcome", "success", "collision",
              "route_completion", "route_length_m", "distance_to_goal_m", "time_s", "time_limit_s", "steps",
              "noise_events", "wall_s", "video")


class BenchmarkError(RuntimeError):
    """The run cannot start (e.g. the output directory holds another run)."""


@dataclass(frozen=True)
class BenchmarkConfig:
    """Options of a benchmark run.

    agent: registered name or ``module:factory``; agent_kwargs: passed to its factory.
    tasks: task names (Table IV order). episodes_per_task: 60 in the paper (12 per weather).
    seed: fixes every episode's route, traffic and noise, the same for every agent.
    noise_period_s: AddNoise period [s] (5 in the benchmark); noise_enabled: False for a noise-free check.
    route_length_m: (min, max) route length [m]; None keeps the env's default (200..500).
    """

    agent: str = "expert"
    agent_kwargs: dict = field(default_factory=dict)
    tasks: tuple[str, ...] = tuple(TASKS)
    episodes_per_task: int = 60
    seed: int = 0
    noise_period_s: float = 5.0
    noise_enabled: bool = True
    route_length_m: tuple[float, float] | None = None

    def to_json(self) -> dict:
        d = asdict(self)
        d["tasks"] = list(self.tasks)
        d["route_length_m"] = list(self.route_length_m) if self.route_length_m else None
        return d

    @classmethod
    def from_json(cls, doc: dict) -> "BenchmarkConfig":
        """The options a run wrote with ``to_json`` (``OUT/benchmark.json``); missing ones take their defaults."""
        known = {f.name for f in fields(cls)}
        d = {k: v for k, v in doc.items() if k in known}
        if "tasks" in d:
            d["tasks"] = tuple(d["tasks"])
        if d.get("route_length_m"):
            d["route_length_m"] = tuple(d["route_length_m"])
        return cls(**d)

    def identity(self) -> dict:
        """What must match for a rerun to reuse finished episodes (the task list may grow)."""
        d = self.to_json()
        d.pop("tasks")
        return d

    @property
    def noise(self) -> NoiseConfig:
        return NoiseConfig.benchmark(period_s=self.noise_period_s, enabled=self.noise_enabled)


@dataclass
class _State:
    envs: EnvCache
    agent: Agent

    def close(self) -> None:
        self.envs.close()


def episode_file(out: Path, ep: BenchmarkEpisode) -> Path:
    return out / "episodes" / ep.task / f"ep_{ep.spec.index:04d}.json"


#: Where a run directory keeps its finished episodes (``episode_file``), relative to it.
EPISODE_GLOB = "episodes/*/ep_*.json"


def read_episodes(out: str | Path, task: str = "") -> list[dict]:
    """The finished episodes of run directory ``out`` (each ``ep_*.json``: its row and its trace), in
    task and index order; only the tasks whose name contains ``task``. A directory without any is an
    empty list."""
    return [json.loads(p.read_text()) for p in sorted(Path(out).glob(EPISODE_GLOB)) if task in p.parent.name]


def video_file(out: Path, ep: BenchmarkEpisode) -> Path:
    return episode_file(out, ep).with_suffix(".mp4")


def _atomic_json(path: Path, doc: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path, "w") as f:
        json.dump(doc, f, indent=1, sort_keys=True)


def start_episode(envs: EnvCache, agent: Agent, cfg: BenchmarkConfig, ep: BenchmarkEpisode, render: bool = False):
    """The env of ``ep`` (from ``envs``, built with the task's and the agent's options; ``render``: with
    ``render_mode="rgb_array"``, for videos), reset to the episode's seed and weather, and the agent
    reset with its description: ``(env, obs, info)``."""
    s = ep.spec
    options = {k: v for k, v in dict(getattr(agent, "env_options", None) or {}).items() if k not in TASK_KEYS}
    options.setdefault("camera_enabled", bool(agent.needs_camera))
    options.setdefault("privileged_info", needs_privileged(agent))
    if render:
        options["render_mode"] = "rgb_array"
    if cfg.route_length_m:
        options["route_length_m"] = tuple(cfg.route_length_m)
    # The weather is chosen per reset, so one env serves every weather of a task.
    env = envs.get(cfg.noise, town=s.town, vehicle=s.vehicle, traffic=s.traffic, **options)
    obs, info = env.reset(seed=s.seed, options={"weather": s.weather})
    agent.reset(EpisodeDescription.of(env))
    return env, obs, info


def run_episode(ep: BenchmarkEpisode, setup: tuple[str, BenchmarkConfig, str, RecordConfig], state: _State | None):
    """Pool job: drive one benchmark episode and write its result file (and its video, if kept)."""
    out, cfg, spec_str, record = setup
    if state is None:
        state = _State(EnvCache(), make_agent(spec_str, **cfg.agent_kwargs))
    agent, s = state.agent, ep.spec
    t0 = time.perf_counter()
    env, obs, info = start_episode(state.envs, agent, cfg, ep, render=record.enabled)
    recorder = EpisodeRecorder(video_file(Path(out), ep), env.metadata["render_fps"]) if record.enabled else None
    if recorder is not None:
        recorder.frame(env, obs, info, agent)
    steps = 0
    signals = getattr(agent, "signals", None)  # per-step numbers an agent reports (e.g. its uncertainty)
    trace: dict[str, list] = {"time_s": [], "route_progress_m": [], "speed": [], "noise": [], "command": [],
                              "lane_offset_m": []}
    while True:
        action = agent.act(obs, info)
        for key, value in ({**(signals() if signals else {})}).items():
            trace.setdefault(key, []).append(None if value is None else round(float(value), 4))
        trace["time_s"].append(round(float(info["time_s"]), 3))
        trace["route_progress_m"].append(round(float(info["route_progress_m"]), 2))
        trace["speed"].append(round(float(info["speed"]), 2))
        trace["noise"].append(bool(info.get("noise_active", False)))
        trace["command"].append(int(info["command"]))
        trace["lane_offset_m"].append(round(float(info["lane_offset_m"]), 2))
        obs, _, terminated, truncated, info = env.step(action)
        steps += 1
        if recorder is not None:
            recorder.frame(env, obs, info, agent)
        if terminated or truncated:
            break
    row = {"task": ep.task, "index": s.index, "seed": s.seed, "town": s.town, "vehicle": s.vehicle,
           "traffic": s.traffic, "weather": info["weather"], "outcome": info["outcome"],
           "success": info["outcome"] == "success", "collision": info["collision"],
           "route_completion": float(info["route_completion"]), "route_length_m": float(info["route_length_m"]),
           "distance_to_goal_m": float(info["distance_to_goal_m"]), "time_s": float(info["time_s"]),
           "time_limit_s": float(info["time_limit_s"]), "steps": steps, "noise_events": int(info["noise_events"]),
           "wall_s": time.perf_counter() - t0, "agent": cfg.agent,
           "final_position": [round(float(v), 2) for v in info["position"][:2]]}
    if recorder is not None and recorder.close(keep=record.keeps(row["outcome"])) is not None:
        row["video"] = str(video_file(Path(out), ep).relative_to(out))
    _atomic_json(episode_file(Path(out), ep), {**row, "trace": trace})
    return row, state


def _load_rows(out: Path, episodes: list[BenchmarkEpisode]) -> dict[str, dict]:
    rows = {}
    for ep in episodes:
        path = episode_file(out, ep)
        if path.is_file():
            try:
                doc = json.loads(path.read_text())
                doc.pop("trace", None)
                rows[ep.key] = doc
            except json.JSONDecodeError:
                path.unlink()  # cannot happen with atomic writes; rerun it rather than trust it
    return rows


def _keep_first_videos(out: Path, episodes: list[BenchmarkEpisode], rows: dict[str, dict], limit: int) -> None:
    """``--record-max``: keep the videos of the first ``limit`` recorded episodes in the run's order; the
    others' files go, and their rows and episode files lose the ``video`` entry."""
    recorded = [ep for ep in episodes if rows[ep.key].get("video")]
    for ep in recorded[limit:]:
        video_file(out, ep).unlink(missing_ok=True)
        rows[ep.key].pop("video")
        doc = json.loads(episode_file(out, ep).read_text())
        doc.pop("video", None)
        _atomic_json(episode_file(out, ep), doc)


def run_benchmark(out: str | Path, cfg: BenchmarkConfig, workers: int = 1, progress: bool = True,
                  backend: Backend = LOCAL, record: RecordConfig = RecordConfig()) -> dict[str, Any]:
    """Run every missing episode of ``cfg`` into ``out`` (on ``backend``; ``record``: which episodes keep
    a video); write and return the per-task results. Recording never changes a result."""
    out = Path(out)
    if record.enabled:
        from vtg_gym.render.video import mp4_codec

        mp4_codec()  # OpenCV missing, or no codec: fail before anything runs
    spec_str = agent_spec(cfg.agent)
    try:  # fail here, before anything is written, on options the agent rejects (a typo, a missing checkpoint)
        check_buildable(cfg.agent, cfg.agent_kwargs)
    except ValueError as e:
        raise BenchmarkError(str(e)) from e
    out.mkdir(parents=True, exist_ok=True)
    meta_path = out / "benchmark.json"
    if meta_path.is_file() and not any(out.glob(EPISODE_GLOB)):
        meta_path.unlink()  # a run that finished no episode: nothing to keep its options for
    if meta_path.is_file():
        old = json.loads(meta_path.read_text())
        old_id = {k: v for k, v in old.items() if k != "tasks"}
        if old_id != cfg.identity():
            diff = {k: (old_id.get(k), v) for k, v in cfg.identity().items() if old_id.get(k) != v}
            raise BenchmarkError(f"{out} holds a benchmark run with other options; differences (old, new): {diff}. "
                                 "Choose another --out")
    _atomic_json(meta_path, cfg.to_json())
    for tmp in [*out.glob("episodes/*/.ep_*.tmp"), *out.glob("episodes/*/.ep_*.tmp.mp4")]:
        tmp.unlink(missing_ok=True)
    episodes = [ep for name in cfg.tasks for ep in task_episodes(name, cfg.episodes_per_task, cfg.seed)]
    rows = _load_rows(out, episodes)
    todo = [ep for ep in episodes if ep.key not in rows]
    bar = None
    if progress:
        bar = progress_bar(len(episodes), initial=len(rows), unit="ep", desc=f"benchmark {cfg.agent}")
    t0 = time.perf_counter()

    def finished(ep, row) -> dict[str, str]:
        rows[ep.key] = row
        return {"task": ep.task, "last": row["outcome"]}

    interrupted = run_all(JOB, todo, (str(out), cfg, spec_str, record), workers, finished, bar, backend)
    wall = time.perf_counter() - t0
    if record.max_videos:
        _keep_first_videos(out, [ep for ep in episodes if ep.key in rows], rows, record.max_videos)
    results = {}
    for name in cfg.tasks:
        task_rows = [rows[ep.key] for ep in episodes if ep.task == name and ep.key in rows]
        if task_rows:
            results[name] = aggregate(task_rows)
    _atomic_json(out / "results.json", results)
    with atomic_open(out / "episodes.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_FIELDS, extrasaction="ignore")
        w.writeheader()
        for ep in episodes:
            if ep.key in rows:
                w.writerow(rows[ep.key])
    print(format_table(cfg.agent, results))
    print(f"this run: {len(todo) if not interrupted else '<' + str(len(todo))} episodes in {wall:.1f} s "
          f"with {workers} worker(s) ({backend.name}); {len(rows)}/{len(episodes)} episodes done; results in {out / 'results.json'}")
    if interrupted:
        print("interrupted: finished episodes are kept; rerun the same command to finish", file=sys.stderr)
        raise KeyboardInterrupt
    return {"results": results, "wall_s": wall, "episodes_run": len(todo)}
