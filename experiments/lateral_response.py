"""How much of the expert's lateral correction a trajectory model predicts (open loop), by its size.

    python -m experiments.lateral_response --model vtgnet=RUNS/vtgnet/best.pt fp=RUNS/fp_b/best.pt \
        --data DATA1 DATA2 ... [--split val] [--every 3] [--point 7]
    python -m experiments.lateral_response --model vtgnet=agents/checkpoints/vtgnet.pt \
        --data ~/vtg_runs/data/heldout --split all --every 1

Closed-loop failures after a perturbation come from plans that do not steer back far enough. This
measures it directly: for every sample of the split, the lateral position x of the plan's ``--point``-th
point (7: 16 control steps, about 1.1 s ahead) against the label's, binned by the label's |x| within
each command (quantiles 0-50-80-95-100 %). ``gain`` is the least-squares slope of predicted on true x
in the bin (1: the whole correction, 0.5: half of it); MAE is in metres. The largest bin of
keep_straight is where the recoveries are.

Every model is evaluated on the same samples: windowed models (VTGNet, its ablations, the baselines)
on their 12-frame windows, the frame planner on each window's last frame and the current speed. The
split is drawn as in training (``--seed``, ratios 0.7 / 0.1 / 0.2), or is every episode of a held-out
dataset (``--split all``); ``--every N`` keeps every N-th episode of it.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field

import numpy as np
import torch

QUANTILES = (0.0, 0.5, 0.8, 0.95, 1.0)


@dataclass
class LateralResponseConfig:
    """Open-loop lateral response of trajectory models, binned by the size of the correction."""

    model: tuple[str, ...]
    """NAME=CHECKPOINT of each model (trajectory models or the frame planner; the first windowed one
    defines the samples)."""
    data: tuple[str, ...]
    """Dataset directories (the ones the models trained on, for their split; or a held-out dataset
    with --split all)."""
    split: str = field(default="val", metadata={"choices": ["train", "val", "test", "all"]})
    """Which split to evaluate (all: every episode, for a dataset no model trained on)."""
    every: int = 3
    """Keep every N-th episode of the split (1: all)."""
    point: int = 7
    """Which future point to compare (0-based; point k is 2(k+1) control steps ahead)."""
    seed: int = 0
    """Split seed (the training runs' --seed)."""
    threads: int = 1
    """torch CPU threads."""

    def __post_init__(self) -> None:
        from agents.trajectory.spec import FUTURE_POINTS

        if self.every < 1:
            raise ValueError(f"--every must be >= 1, got {self.every}")
        if not 0 <= self.point < FUTURE_POINTS:
            raise ValueError(f"--point must be in 0..{FUTURE_POINTS - 1}, got {self.point}")
        for m in self.model:
            if "=" not in m:
                raise ValueError(f"--model takes NAME=CHECKPOINT, got {m!r}")


def response_rows(pred_x: np.ndarray, true_x: np.ndarray) -> list[tuple[float, float, int, float, float]]:
    """(low, high, n, MAE [m], gain) per |true_x| quantile bin."""
    edges = np.quantile(np.abs(true_x), QUANTILES)
    rows = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        b = (np.abs(true_x) >= lo) & (np.abs(true_x) <= hi)
        gain = float((pred_x[b] * true_x[b]).sum() / max(float((true_x[b] ** 2).sum()), 1e-9))
        rows.append((float(lo), float(hi), int(b.sum()), float(np.abs(pred_x[b] - true_x[b]).mean()), gain))
    return rows


@torch.no_grad()
def frame_planner_predictions(model, data, pred) -> np.ndarray:
    """The frame planner's plans [N,22,3] on the last frame and speed of each of ``pred``'s windows."""
    out = np.zeros_like(pred.trajectory)
    model.eval()
    for e in np.unique(pred.episode):
        rows = np.flatnonzero(pred.episode == e)
        frames = data.load_frames(int(e))
        for i in range(0, len(rows), 256):
            r = rows[i:i + 256]
            plan = model(frames[pred.step[r]], torch.from_numpy(pred.motions[r, -1, 2]),
                         torch.from_numpy(pred.command[r]))
            out[r] = plan.trajectory.numpy()
    return out


def main(argv: list[str] | None = None) -> int:
    from agents.data.offline import OfflineData
    from agents.dataclass_cli import parse
    from agents.evaluate import predict
    from agents.train.checkpoint import CheckpointError, load_model
    from agents.trajectory.spec import COMMANDS

    cfg = parse(LateralResponseConfig, argv, prog="python -m experiments.lateral_response")
    torch.set_num_threads(cfg.threads)
    try:
        models = {name: load_model(path)[0] for name, path in (m.split("=", 1) for m in cfg.model)}
    except CheckpointError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    sizes = {(m.config.input_height, m.config.input_width) for m in models.values()}
    if len(sizes) != 1:
        print(f"error: the models take different input sizes {sorted(sizes)}; compare models of one size",
              file=sys.stderr)
        return 2
    data = OfflineData(list(cfg.data), sizes.pop(), (0.7, 0.1, 0.2), cfg.seed, frame_splits=())
    data.keep_every(cfg.split, cfg.every)
    windowed = {n: m for n, m in models.items() if hasattr(m, "forward_shared")}
    if not windowed:
        print("error: pass at least one windowed trajectory model (VTGNet or a baseline): its windows "
              "define the samples", file=sys.stderr)
        return 2
    first = next(iter(windowed))
    ref = predict(windowed[first], data, cfg.split, first)
    plans = {first: ref.trajectory}
    for name, m in models.items():
        if name != first:
            plans[name] = (predict(m, data, cfg.split, name).trajectory if name in windowed
                           else frame_planner_predictions(m, data, ref))
    k = cfg.point
    which = "every episode" if cfg.split == "all" else f"the {cfg.split} split"
    print(f"{len(data.split(cfg.split))} episodes ({which}, every {cfg.every}), {len(ref.command)} samples; "
          f"lateral x of point {k} ({2 * (k + 1)} control steps ahead)")
    for c, name in enumerate(COMMANDS):
        m = ref.command == c
        if not m.any():
            continue
        true_x = ref.target[m, k, 0]
        print(f"\n{name}: {int(m.sum())} samples")
        print("| true abs(x) [m] | n | " + " | ".join(f"{n} MAE | {n} gain" for n in plans) + " |")
        print("|---|---|" + "---|---|" * len(plans))
        table = {n: response_rows(p[m, k, 0], true_x) for n, p in plans.items()}
        for i, (lo, hi, n, _, _) in enumerate(table[first]):
            cells = " | ".join(f"{table[p][i][3]:.3f} | {table[p][i][4]:.2f}" for p in plans)
            print(f"| {lo:.2f}-{hi:.2f} | {n} | {cells} |")
    return 0


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
