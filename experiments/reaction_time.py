"""How late a trajectory agent's plan reacted to the road user it hit, against the expert on the same states.

    python -m experiments.reaction_time --run ~/vtg_runs/diag33/release [--classes pedestrian vehicle] \\
        [--out experiments/results/reaction_time]

``experiments.collision_response`` says what the plan did before each collision; this says whether it
was late, and by how much. Each collision episode of the run (of the ``--classes``) is driven again,
identically (``experiments.replay_episode``: the run's agent, seed, episodes per task, noise), with the
privileged expert shadowing it: on every state the agent reaches, the expert decides what it would do;
it never drives. A replay whose outcome differs from the run's is reported and left out. Per episode,
within ``--window`` s before the collision:

* **warning**: the first step of the last unbroken stretch, ending at the collision, on which the
  traffic made the expert want to be at least ``--margin`` m/s slower than the vehicle was (its
  obstacle limit below speed - margin). ``lead`` is how long before the impact that was. No warning:
  the expert saw nothing ahead to brake for (hit from the side or from behind, or on a path the
  expert's prediction did not cover);
* **hard**: the expert needed braking beyond comfortable at the warning's first step (the state was
  near unavoidable already: a walker stepping out close, or the agent arriving too fast);
* **response**: the first step from the warning on whose plan's slowest point is ``--margin`` m/s
  below the speed; ``delay`` is its time after the warning. None: the plan never slowed before impact.

With ``--out``, every replayed episode's numbers are kept in ``OUT/episodes/`` as they finish, and a
rerun replays only the missing ones.
"""

from __future__ import annotations

import json
import math
import sys
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from experiments.result_files import write_results
from vtg_gym.benchmark.runner import read_episodes

CLASSES = ("pedestrian", "vehicle")


@dataclass
class ReactionTimeConfig:
    """When the expert would have braked for what a trajectory agent hit, and when its plan did."""

    run: str
    """A benchmark output directory of a trajectory agent (benchmark.json, episodes/<task>/ep_*.json)."""
    classes: tuple[str, ...] = CLASSES
    """Collision classes to replay (pedestrian, vehicle)."""
    window: float = 5.0
    """Seconds before the collision to look for the expert's warning [s]."""
    margin: float = 1.0
    """A plan or limit this much below the current speed counts as slowing [m/s]."""
    task: str = ""
    """Only the tasks whose name contains this ('' = every task; e.g. NewVehicle-Dynamic)."""
    limit: int = 0
    """Replay at most this many collisions per class, in task and index order (0: all)."""
    out: str = ""
    """Directory for reaction_time.md / .json and the per-episode files ('' = print only)."""

    def __post_init__(self) -> None:
        bad = [c for c in self.classes if c not in CLASSES]
        if not self.classes or bad:
            raise ValueError(f"--classes takes one or more of {list(CLASSES)}, got {list(self.classes)}")
        if self.window <= 0:
            raise ValueError(f"--window must be > 0 s, got {self.window}")
        if self.margin < 0:
            raise ValueError(f"--margin must be >= 0 m/s, got {self.margin}")
        if self.limit < 0:
            raise ValueError(f"--limit must be >= 0 (0: all), got {self.limit}")


def collision_episodes(run: Path, classes: tuple[str, ...], limit: int = 0, task: str = "") -> list[dict]:
    """The run's episode results that ended in a collision of ``classes``, in task and index order; only
    the tasks whose name contains ``task``."""
    found: dict[str, list[dict]] = {c: [] for c in classes}
    for ep in read_episodes(run, task):
        if ep.get("outcome") == "collision" and ep.get("collision") in found:
            found[ep["collision"]].append(ep)
    return [ep for c in classes for ep in (found[c][:limit] if limit else found[c])]


def episode_timing(rows: list[dict], window_s: float, margin_m_s: float) -> dict:
    """The warning, hardness and response of one replayed collision (see the module doc) from its steps
    (``experiments.replay_episode`` rows; the last row is the step before the impact)."""
    t = np.array([float(r["time_s"]) for r in rows])
    v = np.array([float(r["speed_m_s"]) for r in rows])
    limit = np.array([float(r["expert_obstacle_limit_m_s"]) for r in rows])
    plan = np.array([float(r["plan_v_min"]) for r in rows])
    expert = np.array([float(r["expert_v_min"]) for r in rows])
    t_end = float(t[-1])
    warned = limit < v - margin_m_s
    out = {"impact_speed_m_s": float(v[-1]), "warning": False, "lead_s": math.nan, "hard": False,
           "blocker": "", "reason": "", "speed_at_warning_m_s": math.nan, "responded": False,
           "delay_s": math.nan, "halved": False, "delay_half_s": math.nan,
           "plan_min_1s_m_s": math.nan, "expert_min_1s_m_s": math.nan}
    if not warned[-1]:
        return out
    first = len(rows) - 1
    while first > 0 and warned[first - 1] and t[first - 1] >= t_end - window_s:
        first -= 1
    r = rows[first]
    out.update(warning=True, lead_s=t_end - float(t[first]), hard=float(r["expert_hard_decel_m_s2"]) > 0,
               blocker=str(r["expert_blocker"]), reason=str(r["expert_reason"]), speed_at_warning_m_s=float(v[first]))
    second = slice(first, int(np.searchsorted(t, t[first] + 1.0, side="right")))  # the warning's first second
    out.update(plan_min_1s_m_s=float(plan[second].min()), expert_min_1s_m_s=float(expert[second].min()))
    slowed = np.flatnonzero(plan[first:] < v[first:] - margin_m_s)
    if slowed.size:
        out.update(responded=True, delay_s=float(t[first + slowed[0]] - t[first]))
    halved = np.flatnonzero(plan[first:] < 0.5 * v[first:])
    if halved.size:
        out.update(halved=True, delay_half_s=float(t[first + halved[0]] - t[first]))
    return out


def _median(xs: list[float]) -> float:
    xs = [x for x in xs if not math.isnan(x)]
    return float(np.median(xs)) if xs else math.nan


def summarize(records: list[dict]) -> dict[str, dict]:
    """Per collision class: counts, shares and medians over its replayed collisions."""
    out = {}
    for cls in sorted({r["collision"] for r in records}):
        rs = [r for r in records if r["collision"] == cls and r["replay_matches"]]
        w = [r for r in rs if r["warning"]]
        out[cls] = {
            "collisions": len(rs),
            "replay_mismatches": sum(1 for r in records if r["collision"] == cls and not r["replay_matches"]),
            "warned": len(w),
            "lead_s": _median([r["lead_s"] for r in w]),
            "hard": sum(1 for r in w if r["hard"]),
            "responded": sum(1 for r in w if r["responded"]),
            "delay_s": _median([r["delay_s"] for r in w if r["responded"]]),
            "halved": sum(1 for r in w if r["halved"]),
            "delay_half_s": _median([r["delay_half_s"] for r in w if r["halved"]]),
            "speed_at_warning_m_s": _median([r["speed_at_warning_m_s"] for r in w]),
            "plan_min_1s_m_s": _median([r["plan_min_1s_m_s"] for r in w]),
            "expert_min_1s_m_s": _median([r["expert_min_1s_m_s"] for r in w]),
            "impact_speed_m_s": _median([r["impact_speed_m_s"] for r in rs]),
            "reasons": dict(sorted(Counter(r["reason"] or "none" for r in w).items())),
        }
    return out


def _pct(k: int, n: int) -> str:
    return f"{k} ({100.0 * k / n:.0f}%)" if n else "0"


def render(summary: dict[str, dict], cfg: dict) -> str:
    where = f" (tasks containing `{cfg['task']}`)" if cfg.get("task") else ""
    lines = [f"Replayed collisions of `{cfg['run']}`{where} with the expert shadowing (window {cfg['window']} s, "
             f"margin {cfg['margin']} m/s). `warned`: the expert wanted to slow for traffic before the impact; "
             "`lead`: how long before (median); `hard`: it needed braking beyond comfortable at once; "
             "`plan slowed`: the agent's plan slowed by the margin after the warning, `halved`: to under half the "
             "speed; `delay`: their median lag after the warning; `slowest planned`: the slowest point of the "
             "agent's and of the expert's plans within the warning's first second (median); `why`: what set the "
             "expert's limit at the warning (path: in its path, sweep: crossing its swept path, yield, gate: "
             "a junction).", "",
             "| class | collisions | warned | lead [s] | hard | plan slowed | delay [s] | plan halved | delay [s] "
             "| slowest planned, agent / expert [m/s] | speed at warning / impact [m/s] | why |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for cls, s in summary.items():
        w = s["warned"]
        extra = f" ({s['replay_mismatches']} replays differed, left out)" if s["replay_mismatches"] else ""
        lines.append(f"| {cls} | {s['collisions']}{extra} | {_pct(w, s['collisions'])} | {s['lead_s']:.2f} | "
                     f"{_pct(s['hard'], w)} | {_pct(s['responded'], w)} | {s['delay_s']:.2f} | "
                     f"{_pct(s['halved'], w)} | {s['delay_half_s']:.2f} | "
                     f"{s['plan_min_1s_m_s']:.1f} / {s['expert_min_1s_m_s']:.1f} | "
                     f"{s['speed_at_warning_m_s']:.1f} / {s['impact_speed_m_s']:.1f} | "
                     + ", ".join(f"{k} {n}" for k, n in s["reasons"].items()) + " |")
    return "\n".join(lines) + "\n"


def replay_collision(ep: dict, bench_doc: dict, window_s: float, margin_m_s: float) -> dict:
    """Drive ``ep`` again with the expert shadowing; its timing, and whether the replay ended as the run did."""
    from experiments.replay_episode import ReplayConfig, replay
    from vtg_gym.benchmark.runner import BenchmarkConfig

    bench = BenchmarkConfig.from_json(bench_doc)
    cfg = ReplayConfig(task=ep["task"], index=int(ep["index"]), agent=bench.agent,
                       episodes_per_task=bench.episodes_per_task, seed=bench.seed)
    info, rows = replay(cfg, echo=lambda *_: None, bench=bench)
    same = info.get("outcome") == ep["outcome"] and info.get("collision") == ep["collision"]
    rec = {"task": ep["task"], "index": int(ep["index"]), "collision": ep["collision"], "replay_matches": bool(same),
           "replay_outcome": f"{info.get('outcome')}/{info.get('collision')}", "steps": len(rows)}
    rec.update(episode_timing(rows, window_s, margin_m_s))
    return rec


def main(argv: list[str] | None = None) -> int:
    from agents.dataclass_cli import parse
    from experiments.paths import portable

    cfg = parse(ReactionTimeConfig, argv, prog="python -m experiments.reaction_time")
    run = Path(cfg.run).expanduser()
    if not (run / "benchmark.json").is_file():
        print(f"error: {cfg.run} is not a benchmark output directory (no benchmark.json)", file=sys.stderr)
        return 2
    bench_doc = json.loads((run / "benchmark.json").read_text())
    episodes = collision_episodes(run, tuple(cfg.classes), cfg.limit, cfg.task)
    if not episodes:
        where = f" in tasks containing {cfg.task!r}" if cfg.task else ""
        print(f"error: {cfg.run} has no {' or '.join(cfg.classes)} collisions{where} to replay", file=sys.stderr)
        return 2
    keep = Path(cfg.out) / "episodes" if cfg.out else None
    records = []
    for i, ep in enumerate(episodes):
        f = keep / f"{ep['task']}_{int(ep['index']):04d}.json" if keep else None
        if f is not None and f.is_file():
            rec = json.loads(f.read_text())
        else:
            rec = replay_collision(ep, bench_doc, cfg.window, cfg.margin)
            if f is not None:
                f.parent.mkdir(parents=True, exist_ok=True)
                f.write_text(json.dumps(rec, indent=1))
        records.append(rec)
        print(f"[{i + 1}/{len(episodes)}] {rec['task']} ep {rec['index']} ({rec['collision']}): "
              f"warned {rec['warning']}, lead {rec['lead_s']:.2f} s, plan responded {rec['responded']}"
              + ("" if rec["replay_matches"] else f"; replay ended {rec['replay_outcome']} (left out)"),
              flush=True)
    conf = {"run": portable(cfg.run), "window": cfg.window, "margin": cfg.margin, "classes": list(cfg.classes),
            "task": cfg.task}
    summary = summarize(records)
    text = render(summary, conf)
    print()
    print(text)
    if cfg.out:
        write_results(cfg.out, "reaction_time", text, {"config": conf, "summary": summary, "episodes": records})
    return 0


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
