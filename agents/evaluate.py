"""Open-loop evaluation of a trajectory model on a split: predictions and the paper's metric tables.

    python -m agents.evaluate --checkpoint runs/vtgnet/best.pt --data data/town01 --out runs/vtgnet/eval

The split is the one the model was trained with (seed and ratios from the checkpoint, and every
dataset it trained on, in the same order), so "test" means the same episodes as in training. Writes
``predictions.npz``, ``metrics.md`` and ``metrics.csv`` (overall, per weather, per command, per part of
the route: in a turn, the seconds after one, the straight, ``vtg_gym.routing.route_parts``), and
the not-learned reference on the same samples (keep the current speed, straight ahead) with the
model's E_ad as a share of it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import torch

from agents.data.batching import build_trajectory_batch, make_clips, pack_batches
from agents.data.offline import OfflineData
from agents.metrics import (command_names, constant_velocity, csv_table, markdown_table, per_sample_metrics,
                            summarize)
from agents.trajectory.spec import COMMANDS, STRIDE
from vtg_gym.atomic import atomic_open
from vtg_gym.routing.route_parts import PARTS, step_parts


@dataclass
class Predictions:
    """Per-sample outputs of one model on one split (N samples)."""

    model: str
    trajectory: np.ndarray        # [N,22,3]
    log_var: np.ndarray | None    # [N,22,3]
    attention: np.ndarray | None  # [N,12]
    target: np.ndarray            # [N,22,3]
    motions: np.ndarray           # [N,12,3] raw past motions
    command: np.ndarray           # [N]
    weather: np.ndarray           # [N] str
    episode: np.ndarray           # [N] episode index in the dataset
    step: np.ndarray              # [N]
    point_dt: float
    part: np.ndarray | None = None  # [N] str: the part of the route (route_parts.PARTS); None in older files

    @property
    def v0(self) -> np.ndarray:
        return self.motions[:, -1, 2]

    def save(self, path: str | os.PathLike) -> None:
        arrays = {k: v for k, v in vars(self).items() if isinstance(v, np.ndarray)}
        arrays["weather"] = self.weather.astype(str)
        if self.part is not None:
            arrays["part"] = self.part.astype(str)
        with atomic_open(path, "wb") as f:
            np.savez_compressed(f, model=np.array(self.model), point_dt=np.array(self.point_dt), **arrays)

    @classmethod
    def load(cls, path: str | os.PathLike) -> Predictions:
        with np.load(path, allow_pickle=False) as z:
            get = {k: z[k] for k in z.files}
        return cls(model=str(get["model"]), trajectory=get["trajectory"], log_var=get.get("log_var"),
                   attention=get.get("attention"), target=get["target"], motions=get["motions"],
                   command=get["command"], weather=get["weather"].astype(object), episode=get["episode"],
                   step=get["step"], point_dt=float(get["point_dt"]),
                   part=get["part"].astype(object) if "part" in get else None)

    def metric_rows(self) -> dict[str, dict[str, dict[str, float]]]:
        """{"overall" | "weather" | "command" | "part": summarize(...)} ("part" where it is known)."""
        ps = per_sample_metrics(self.trajectory, self.target, self.v0, self.point_dt)
        rows = {"overall": summarize(ps), "weather": summarize(ps, self.weather),
                "command": summarize(ps, command_names(self.command), order=COMMANDS)}
        if self.part is not None:
            rows["part"] = summarize(ps, self.part, order=PARTS)
        return rows

    def reference_rows(self) -> dict[str, dict[str, float]]:
        """The not-learned reference (keep the current speed, straight ahead) on the same samples,
        as ``summarize`` rows."""
        cv = constant_velocity(self.target, self.v0, self.point_dt)
        return summarize(per_sample_metrics(cv, self.target, self.v0, self.point_dt))


@torch.no_grad()
def predict(model: torch.nn.Module, data: OfflineData, split: str, name: str = "", batch_size: int = 64) -> Predictions:
    """Run ``model`` (eval mode, shared-frame batches) on every trajectory sample of ``split``."""
    model.eval()
    episodes = data.split(split)
    for ep in episodes:
        data.load_frames(ep.index)
    plan = pack_batches(make_clips(episodes, lambda ep: ep.windows.valid, 32, STRIDE), batch_size)
    keys = ("trajectory", "log_var", "attention", "target", "motions", "command", "episode", "step")
    parts: dict[str, list[np.ndarray]] = {k: [] for k in keys}
    for item in plan:
        b = build_trajectory_batch(data.episodes, item)
        out = model.forward_shared(b.frames, b.frame_index, b.motions, b.command)
        for k, v in (("trajectory", out.trajectory), ("log_var", out.log_var), ("attention", out.attention)):
            if v is not None:
                parts[k].append(v.numpy())
        parts["target"].append(b.target.numpy())
        parts["motions"].append(b.motions.numpy())
        parts["command"].append(b.command.numpy())
        parts["episode"].append(b.episode)
        parts["step"].append(b.step)
    if not parts["target"]:
        raise ValueError(f"split {split!r} has no trajectory samples")
    cat = {k: (np.concatenate(v) if v else None) for k, v in parts.items()}
    weather = np.asarray([data.episodes[e].weather for e in cat["episode"]], dtype=object)
    dt = data.episodes[int(cat["episode"][0])].dt
    return Predictions(name, cat["trajectory"], cat["log_var"], cat["attention"], cat["target"], cat["motions"],
                       cat["command"], weather, cat["episode"], cat["step"], dt * STRIDE,
                       route_part(data, cat["episode"], cat["step"]))


def route_part(data: OfflineData, episode: np.ndarray, step: np.ndarray) -> np.ndarray:
    """[N] str: the part of the route (``route_parts.PARTS``) of each sample, from its episode's commands."""
    by_episode = {int(e): step_parts(data.episodes[int(e)].time_s, data.episodes[int(e)].command)
                  for e in np.unique(episode)}
    return np.asarray([PARTS[by_episode[int(e)][int(s)]] for e, s in zip(episode, step)], dtype=object)


def metrics_markdown(pred: Predictions, title: str = "") -> str:
    rows = pred.metric_rows()
    blocks = [f"## {title or pred.model}", ""]
    for group, table in rows.items():
        blocks += [f"### {group}", "", markdown_table(table, first=group), ""]
    ref = pred.reference_rows()
    share = rows["overall"]["all"]["e_ad"] / ref["all"]["e_ad"]
    blocks += ["### reference: keep the current speed, straight ahead", "",
               markdown_table(ref, first="reference", bold_best=False), "",
               f"E_ad of the model / E_ad of the reference: {share:.2f}", ""]
    return "\n".join(blocks)


@dataclass
class EvaluateConfig:
    """Evaluate a trajectory model checkpoint on a split of a dataset (open loop)."""

    checkpoint: str
    """Checkpoint file (best.pt or last.pt of a training run)."""
    data: tuple[str, ...]
    """Dataset directories (the ones the model was trained on, in the same order, for the same split)."""
    out: str
    """Directory for predictions.npz, metrics.md and metrics.csv."""
    split: Literal["train", "val", "test", "all"] = "test"
    """Which split to evaluate ("all": every episode, for a held-out dataset the model never trained on)."""


def main(argv: list[str] | None = None) -> int:
    import sys

    from agents.dataclass_cli import parse
    from agents.train.checkpoint import CheckpointError, load_model

    cfg = parse(EvaluateConfig, argv, prog="python -m agents.evaluate")
    try:
        model, doc = load_model(cfg.checkpoint)
    except CheckpointError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if not hasattr(model, "forward_shared"):
        print(f"error: {doc['model']['name']} is not a trajectory model; open-loop metrics do not apply",
              file=sys.stderr)
        return 2
    from vtg_gym.dataset import DatasetError

    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)  # an --out that cannot be a folder fails now, before the predictions
    train_cfg = doc.get("train", {}).get("config", {})
    mc = doc["model"]["config"]
    try:
        data = OfflineData(list(cfg.data), (mc["input_height"], mc["input_width"]),
                           train_cfg.get("split", (0.7, 0.1, 0.2)), train_cfg.get("seed", 0), frame_splits=())
        pred = predict(model, data, cfg.split, doc["model"]["name"])
    except (DatasetError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    pred.save(out / "predictions.npz")
    md = metrics_markdown(pred, f"{doc['model']['name']} on {cfg.split} ({len(pred.command)} samples)")
    (out / "metrics.md").write_text(md + "\n")
    rows = pred.metric_rows()
    (out / "metrics.csv").write_text("".join(csv_table(table, first=g) for g, table in rows.items()))
    print(md)
    return 0


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
