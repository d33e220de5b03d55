"""Does a trajectory model plan the expert's stops, and how late (open loop, on recorded driving)?

    python -m experiments.stop_response --checkpoint agents/checkpoints/vtgnet.pt \\
        --data ~/vtg_runs/data/heldout --split all [--out experiments/results/stop_response]

In traffic VTGNet collides with the vehicles and pedestrians the expert brakes for (Table IV). This
asks where that comes from, on the expert's own recorded driving (where every stop is labelled):

* **stop samples**: the vehicle is moving (current speed above ``--moving-speed``) and the expert's
  plan stops: its speed at the plan's last point (3 s ahead) is below ``--stop-speed``. The model
  "plans the stop" when its own plan's last speed is below ``--stop-speed`` too. **Recall**: the
  share of stop samples where it does; **false stops**: the share of samples where the expert drives
  on (last speed above ``--go-speed``) but the model plans a stop.
* **stop events**: runs of consecutive stop samples in an episode (each run one stop). The **lag**
  is how long after the expert's plan first stops the model's first does, within the event; an event
  where it never does is **missed**. A model that only copies the motion history (the copycat
  problem) stops late: once the recorded vehicle has already slowed.

Each number is given twice: with the recorded motion history, and with straight driving at the
current speed instead (``straight history``: the plan then rests on the frames and the speed alone,
as ``TrajectoryPlanner(straight_history=True)`` drives). Only the frames can show why to stop.
"""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass, field

import numpy as np
import torch

from agents.data.splits import EVAL_SPLITS
from agents.trajectory.spec import STRIDE
from agents.trajectory.stops import MOVING_SPEED_M_S, STOP_SPEED_M_S, stop_samples
from experiments.result_files import write_results


@dataclass
class StopResponseConfig:
    """Open-loop stop recall and lag of a trajectory model on recorded expert driving."""

    data: tuple[str, ...]
    """Dataset directories (a held-out dataset with --split all, or the model's own with val/test)."""
    checkpoint: str = ""
    """A windowed trajectory model ('' = the released VTGNet)."""
    split: str = field(default="all", metadata={"choices": list(EVAL_SPLITS)})
    """Which episodes ('all': every episode, for a dataset the model never trained on)."""
    moving_speed: float = MOVING_SPEED_M_S
    """A sample counts when the vehicle moves faster than this [m/s]."""
    stop_speed: float = STOP_SPEED_M_S
    """A plan stops when its speed 3 s ahead is below this [m/s]."""
    go_speed: float = 5.0
    """The expert drives on when its plan's speed 3 s ahead is above this [m/s] (for false stops)."""
    plan_stop_speed: float = 0.0
    """The model's plan counts as a stop when its speed 3 s ahead is below this (0: --stop-speed); a
    higher one asks how often a hedged plan is a stop (the tracker's ``commit_stop_end_speed_m_s``) [m/s]."""
    out: str = ""
    """Directory for stop_response.md and .json ('' = print only)."""
    threads: int = 1
    """torch CPU threads."""

    def __post_init__(self) -> None:
        if not 0 < self.stop_speed < self.go_speed:
            raise ValueError(f"need 0 < --stop-speed < --go-speed, got {self.stop_speed} and {self.go_speed}")
        if self.moving_speed <= 0:
            raise ValueError(f"--moving-speed must be positive, got {self.moving_speed}")
        if self.plan_stop_speed < 0:
            raise ValueError(f"--plan-stop-speed must be >= 0 (0: --stop-speed), got {self.plan_stop_speed}")


class StraightHistory(torch.nn.Module):
    """A windowed model that sees straight driving at the current speed instead of its motion history."""

    def __init__(self, model: torch.nn.Module):
        super().__init__()
        self.model = model

    def forward_shared(self, frames, frame_index, motions, command):  # noqa: D102
        from agents.train.tasks import straight_history

        rows = torch.ones(motions.shape[0], dtype=torch.bool)
        return self.model.forward_shared(frames, frame_index, straight_history(motions, rows), command)


def stop_events(episode: np.ndarray, step: np.ndarray, stop: np.ndarray, gap: int) -> list[np.ndarray]:
    """Sample indices of each stop event: runs of ``stop`` samples of one episode whose steps follow
    each other (at most ``gap`` steps apart), in step order."""
    events = []
    for e in np.unique(episode[stop]):
        rows = np.flatnonzero((episode == e) & stop)
        rows = rows[np.argsort(step[rows])]
        breaks = np.flatnonzero(np.diff(step[rows]) > gap) + 1
        events += [r for r in np.split(rows, breaks) if len(r)]
    return events


def sample_spacing(episode: np.ndarray, step: np.ndarray) -> int:
    """The usual number of control steps between an episode's consecutive samples (the events' gap)."""
    diffs = [np.diff(np.sort(step[episode == e])) for e in np.unique(episode)]
    diffs = np.concatenate([d for d in diffs if d.size]) if any(d.size for d in diffs) else np.array([1])
    return max(int(np.median(diffs)), 1)


def response(pred_v: np.ndarray, true_v: np.ndarray, speed: np.ndarray, episode: np.ndarray, step: np.ndarray,
             dt_s: float, gap: int, cfg: StopResponseConfig) -> dict:
    """Recall, false stops and the lag of the model's stops (``pred_v``, ``true_v``: each sample's plan
    speed 3 s ahead [m/s]; ``speed``: its current speed; ``dt_s``: seconds per step)."""
    moving = speed > cfg.moving_speed
    expert_stop = stop_samples(speed, true_v, cfg.moving_speed, cfg.stop_speed)
    model_stop = pred_v < (cfg.plan_stop_speed or cfg.stop_speed)
    drives_on = moving & (true_v > cfg.go_speed)
    lags, missed = [], 0
    events = stop_events(episode, step, expert_stop, gap)
    for rows in events:
        hit = np.flatnonzero(model_stop[rows])
        if hit.size == 0:
            missed += 1
        else:
            lags.append(float(step[rows[hit[0]]] - step[rows[0]]) * dt_s)
    return {"moving_samples": int(moving.sum()), "stop_samples": int(expert_stop.sum()),
            "recall": float(model_stop[expert_stop].mean()) if expert_stop.any() else float("nan"),
            "mean_planned_speed_at_stops_m_s": float(pred_v[expert_stop].mean()) if expert_stop.any() else float("nan"),
            "drive_on_samples": int(drives_on.sum()),
            "false_stop_share": float(model_stop[drives_on].mean()) if drives_on.any() else float("nan"),
            "events": len(events), "missed_events": missed,
            "median_lag_s": float(np.median(lags)) if lags else float("nan"),
            "lags_s": lags}


def render(doc: dict) -> str:
    cfg = doc["config"]
    rows = doc["variants"]
    lines = ["# Does the model plan the expert's stops? (open loop)", "",
             f"Model `{cfg['checkpoint'] or 'agents/checkpoints/vtgnet.pt'}` on {doc['episodes']} episodes "
             f"(`--split {cfg['split']}`), {doc['samples']} samples. A sample is moving above "
             f"{cfg['moving_speed']:g} m/s; the expert's plan stops when its speed 3 s ahead is below {cfg['stop_speed']:g} m/s, "
             f"the model's when below {cfg.get('plan_stop_speed') or cfg['stop_speed']:g} m/s; "
             f"the expert drives on above {cfg['go_speed']:g} m/s.", "",
             "| | " + " | ".join(rows) + " |", "|---|" + "---|" * len(rows)]

    def row(label, fmt):
        lines.append(f"| {label} | " + " | ".join(fmt(v) for v in rows.values()) + " |")

    row("moving samples where the expert stops", lambda v: f"{v['stop_samples']} of {v['moving_samples']}")
    row("... where the model's plan stops too (recall)", lambda v: f"{100 * v['recall']:.1f}%")
    row("... the model's mean planned speed 3 s ahead", lambda v: f"{v['mean_planned_speed_at_stops_m_s']:.2f} m/s")
    row("samples where the expert drives on: the model stops (false stops)",
        lambda v: f"{100 * v['false_stop_share']:.1f}% of {v['drive_on_samples']}")
    row("stop events", lambda v: f"{v['events']}")
    row("... missed (the model never plans the stop)", lambda v: f"{v['missed_events']}")
    row("... median lag of the model's first stop after the expert's", lambda v: f"{v['median_lag_s']:.2f} s")
    lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from agents.data.offline import OfflineData
    from agents.dataclass_cli import parse
    from agents.evaluate import predict
    from agents.release import released
    from agents.train.checkpoint import CheckpointError, load_model
    from experiments.paths import portable

    cfg = parse(StopResponseConfig, argv, prog="python -m experiments.stop_response")
    torch.set_num_threads(cfg.threads)
    try:
        model, doc = load_model(cfg.checkpoint or str(released("vtgnet")))
        if not hasattr(model, "forward_shared"):
            raise ValueError(f"{doc['model']['name']!r} is not a windowed trajectory model")
        tc = doc.get("train", {}).get("config", {})
        data = OfflineData(list(cfg.data), (model.config.input_height, model.config.input_width),
                           tc.get("split", (0.7, 0.1, 0.2)), tc.get("seed", 0), frame_splits=())
        variants = {"motion history": model, "straight history": StraightHistory(model)}
        out = {"config": {**asdict(cfg), "data": [portable(d) for d in cfg.data],
                          "checkpoint": portable(cfg.checkpoint) if cfg.checkpoint else "",
                          "out": portable(cfg.out) if cfg.out else ""},
               "episodes": len(data.split(cfg.split)), "variants": {}}
        with torch.no_grad():
            for name, m in variants.items():
                pred = predict(m, data, cfg.split, name)
                step_dt = pred.point_dt / STRIDE  # the plan's points are STRIDE control steps apart
                out["variants"][name] = response(pred.trajectory[:, -1, 2], pred.target[:, -1, 2],
                                                 pred.motions[:, -1, 2], pred.episode, pred.step, step_dt,
                                                 sample_spacing(pred.episode, pred.step), cfg)
                out["samples"] = int(len(pred.step))
    except (CheckpointError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    text = render(out)
    print(text)
    if cfg.out:
        write_results(cfg.out, "stop_response", text, out)
    return 0


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
