"""What single-frame planners see, open loop: their plans' stops and their semantic heads' classes.

    python -m experiments.frame_perception --data ~/vtg_runs/data/sem_heldout \\
        --candidate released=agents/checkpoints/frame_planner.pt plain=RUN_A/best.pt semantic=RUN_B/best.pt \\
        [--out experiments/results/frame_perception]

Does an auxiliary semantic target (``agents.train --semantic-weight``) make a frame encoder find the
walkers and vehicles it must brake for? For every step of the data (a held-out set recorded with
``python -m vtg_gym.collect --semantic``) each candidate frame planner plans from the image, the speed
and the command; this reports, per candidate:

* **plan**: the mean displacement of its plan from the expert's [m] and its speed error 3 s ahead [m/s];
  stop **recall** (the vehicle moves above 3 m/s and the expert's plan ends below 1.5 m/s: does the
  candidate's?; ``agents.trajectory.stops``), overall and where the image shows a pedestrian or a vehicle
  on the road ahead's cells, and its **false stops** (the expert's plan ends above 5 m/s);
* **semantic head** (candidates with one): per class, the recall, precision and IoU of its cell classes
  against the labels pooled onto its grid (``agents.data.semantic``).
"""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass, field

import numpy as np
import torch

from agents.data.splits import EVAL_SPLITS
from agents.trajectory.stops import MOVING_SPEED_M_S, STOP_SPEED_M_S, stop_samples
from experiments.result_files import write_results
from vtg_gym.render.labels import PEDESTRIAN, SEMANTIC_CLASSES, VEHICLE

GO_SPEED_M_S = 5.0  # the expert drives on when its plan's speed 3 s ahead is above this [m/s]


@dataclass
class FramePerceptionConfig:
    """Open-loop plans and semantic classes of frame planners on labelled driving."""

    data: tuple[str, ...]
    """Dataset directories recorded with --semantic (a held-out one with --split all)."""
    candidate: tuple[str, ...] = ()
    """NAME=CHECKPOINT frame planners to compare (none: the released one)."""
    split: str = field(default="all", metadata={"choices": list(EVAL_SPLITS)})
    """Which episodes ('all': every episode, for a dataset no candidate trained on)."""
    out: str = ""
    """Directory for frame_perception.md and .json ('' = print only)."""
    threads: int = 1
    """torch CPU threads."""

    def __post_init__(self) -> None:
        for c in self.candidate:
            if "=" not in c or not c.split("=", 1)[0] or not c.split("=", 1)[1]:
                raise ValueError(f"--candidate takes NAME=CHECKPOINT, got {c!r}")


def road_user_ahead(semantic: torch.Tensor) -> np.ndarray:
    """[T] bool: a pedestrian or vehicle cell in the lower half of the grid's middle third (the road
    the car is about to drive on), from pooled labels [T,h,w]."""
    h, w = semantic.shape[-2:]
    centre = semantic[:, h // 2:, w // 3: w - w // 3]
    return ((centre == PEDESTRIAN) | (centre == VEHICLE)).flatten(1).any(1).numpy()


def class_scores(predicted: np.ndarray, target: np.ndarray) -> dict[str, dict[str, float]]:
    """Per class: recall, precision and IoU of cell classes [N] against the labels [N]."""
    out = {}
    for k, name in enumerate(SEMANTIC_CLASSES):
        p, t = predicted == k, target == k
        tp = float((p & t).sum())
        out[name] = {"cells": int(t.sum()), "recall": tp / t.sum() if t.any() else float("nan"),
                     "precision": tp / p.sum() if p.any() else float("nan"),
                     "iou": tp / (p | t).sum() if (p | t).any() else float("nan")}
    return out


def evaluate(model: torch.nn.Module, data, split: str) -> dict:
    """One candidate on every step of ``split``: plan errors, stop recall, semantic scores."""
    model.eval()
    disp, dv, pred_v, true_v, speed, ahead, pred_cls, true_cls = [], [], [], [], [], [], [], []
    with torch.no_grad():
        for ep in data.split(split):
            if ep.plan is None:
                raise ValueError(f"episode {ep.index} has no expert plans to compare with")
            frames = data.load_frames(ep.index)
            for s in range(0, len(ep), 256):
                out = model(frames[s:s + 256], torch.as_tensor(ep.speed[s:s + 256]),
                            torch.as_tensor(ep.command[s:s + 256]))
                plan, expert = out.trajectory.numpy(), ep.plan[s:s + 256]
                disp.append(np.linalg.norm(plan[..., :2] - expert[..., :2], axis=-1).mean(1))
                dv.append(np.abs(plan[:, -1, 2] - expert[:, -1, 2]))
                pred_v.append(plan[:, -1, 2])
                true_v.append(expert[:, -1, 2])
                if out.semantic is not None:
                    pred_cls.append(out.semantic.argmax(1).numpy().ravel())
                    true_cls.append(ep.semantic[s:s + 256].numpy().ravel())
            speed.append(ep.speed)
            ahead.append(road_user_ahead(ep.semantic))
    pred_v, true_v, speed, ahead = map(np.concatenate, (pred_v, true_v, speed, ahead))
    stops = stop_samples(speed, true_v)
    planned = pred_v < STOP_SPEED_M_S
    drives_on = (speed > MOVING_SPEED_M_S) & (true_v > GO_SPEED_M_S)

    def share(mask):
        return float(planned[mask].mean()) if mask.any() else float("nan")

    doc = {"samples": int(len(speed)), "mean_displacement_m": float(np.concatenate(disp).mean()),
           "end_speed_error_m_s": float(np.concatenate(dv).mean()), "stop_samples": int(stops.sum()),
           "stop_recall": share(stops), "stop_samples_road_user_ahead": int((stops & ahead).sum()),
           "stop_recall_road_user_ahead": share(stops & ahead), "false_stops": share(drives_on),
           "semantic": None}
    if pred_cls:
        doc["semantic"] = class_scores(np.concatenate(pred_cls), np.concatenate(true_cls))
    return doc


def render(doc: dict) -> str:
    rows = doc["candidates"]
    names = list(rows)
    lines = ["# What the frame planners see (open loop)", "",
             f"{doc['episodes']} episodes of `{', '.join(doc['config']['data'])}` (`--split {doc['config']['split']}`), "
             f"{next(iter(rows.values()))['samples']} steps. Stops: moving above {MOVING_SPEED_M_S:g} m/s and the "
             f"expert's plan 3 s ahead below {STOP_SPEED_M_S:g} m/s; 'road user ahead': a pedestrian or vehicle "
             f"cell in the lower middle of the image; false stops: where the expert's plan ends above {GO_SPEED_M_S:g} m/s.",
             "", "| | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]

    def row(label, fmt):
        lines.append(f"| {label} | " + " | ".join(fmt(rows[n]) for n in names) + " |")

    row("mean displacement from the expert's plan [m]", lambda r: f"{r['mean_displacement_m']:.3f}")
    row("speed error 3 s ahead [m/s]", lambda r: f"{r['end_speed_error_m_s']:.2f}")
    row("stop recall", lambda r: f"{100 * r['stop_recall']:.1f}% of {r['stop_samples']}")
    row("... with a road user ahead", lambda r: f"{100 * r['stop_recall_road_user_ahead']:.1f}% of "
        f"{r['stop_samples_road_user_ahead']}")
    row("false stops", lambda r: f"{100 * r['false_stops']:.1f}%")
    sem = [n for n in names if rows[n]["semantic"]]
    if sem:
        lines += ["", "Semantic head, cell classes: recall / precision / IoU (%)", "",
                  "| class | cells | " + " | ".join(sem) + " |", "|---|---|" + "---|" * len(sem)]
        for k in SEMANTIC_CLASSES:
            cells = rows[sem[0]]["semantic"][k]["cells"]
            lines.append(f"| {k} | {cells} | " + " | ".join(
                "{:.0f} / {:.0f} / {:.0f}".format(*(100 * rows[n]["semantic"][k][m] for m in ("recall", "precision", "iou")))
                for n in sem) + " |")
    lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from agents.data.offline import OfflineData
    from agents.dataclass_cli import parse
    from agents.release import released
    from agents.train.checkpoint import CheckpointError, load_model
    from experiments.paths import portable

    cfg = parse(FramePerceptionConfig, argv, prog="python -m experiments.frame_perception")
    torch.set_num_threads(cfg.threads)
    candidates = dict(c.split("=", 1) for c in cfg.candidate) or {"released": str(released("frame_planner"))}
    out = {"config": {**asdict(cfg), "data": [portable(d) for d in cfg.data],
                      "candidate": [f"{n}={portable(p)}" for n, p in candidates.items()],
                      "out": portable(cfg.out) if cfg.out else ""}, "candidates": {}}
    try:
        data = None
        for name, path in candidates.items():
            model, doc = load_model(path)
            if doc["model"]["name"] != "frame_planner":
                raise ValueError(f"{path} is a {doc['model']['name']!r} model, not a frame_planner")
            size = (model.config.input_height, model.config.input_width)
            if data is None or data.frame_size != size:
                data = OfflineData(list(cfg.data), size, frame_splits=())
                for ep in data.split(cfg.split):
                    data.load_semantic(ep.index)
            out["episodes"] = len(data.split(cfg.split))
            out["candidates"][name] = evaluate(model, data, cfg.split)
            print(f"{name}: done", file=sys.stderr)
    except (CheckpointError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    text = render(out)
    print(text)
    if cfg.out:
        write_results(cfg.out, "frame_perception", text, out)
    return 0


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
