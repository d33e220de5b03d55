"""Train the hazard network: ``python -m agents.hazard.train --data DIR [DIR ...] --out DIR``.

The data are collections recorded with ``python -m vtg_gym.collect --semantic``: each frame's labels are
pooled onto the network's output grid (a cell showing any pixel of a road user is that road user;
``agents.data.semantic``, cached beside the dataset) and reduced to background / pedestrian / vehicle.
The network trains from scratch on the train split's frames (``agents.data.splits``: 7:1:2 by episode)
with class-weighted cross entropy, flipped left-right and brightened or darkened at random. After each
epoch it is scored on the validation split (each road-user class's precision, recall and IoU over the
cells) and written to ``OUT/last.pt`` (``--resume`` continues from it); the epoch with the best mean IoU
of the road-user classes is ``OUT/best.pt``, also scored on the test split. ``OUT/log.csv`` has a row
per epoch.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from agents.data.offline import EpisodeData, OfflineData
from agents.data.semantic import class_weights
from agents.dataclass_cli import as_dict
from agents.hazard.checkpoint import save_hazard_net
from agents.hazard.model import CLASSES, HazardNet, HazardNetConfig, hazard_classes
from agents.train.checkpoint import atomic_save
from agents.train.csv_log import CsvLog
from agents.train.run_dir import RunDirConfig, prepare_out_dir, training_main

#: The classes scored and chosen by (every class but the background).
ROAD_USER_CLASSES = CLASSES[1:]


@dataclass
class HazardTrainConfig(RunDirConfig):
    """Train the hazard network on semantic-labelled driving (``python -m vtg_gym.collect --semantic``)."""

    input_height: int = 88
    """Network input height [px] (the camera's images are resized to it if they differ)."""
    input_width: int = 200
    """Network input width [px]."""
    frame_every: int = 1
    """Train on every N-th frame of each episode (consecutive frames are near copies)."""
    batch_size: int = 32
    """Frames per step."""
    lr: float = 2e-3
    """Adam learning rate, cosine-annealed to zero over the epochs."""
    brightness: float = 0.25
    """Each training frame's brightness is scaled by a factor in [1 - this, 1 + this]."""

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("frame_every", "batch_size"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if not 0.0 <= self.brightness < 1.0:
            raise ValueError(f"brightness must be in [0, 1), got {self.brightness}")


def load_labels(data: OfflineData, episodes: list[EpisodeData], grid: tuple[int, int]) -> dict[int, torch.Tensor]:
    """Each episode's labels on ``grid`` as the watch's class ids, uint8 [T,h,w]."""
    return {ep.index: torch.from_numpy(hazard_classes(data.read_semantic(ep.index, grid).numpy()))
            for ep in episodes}


def sample_index(episodes: list[EpisodeData], every: int) -> np.ndarray:
    """(episode position, step) rows [N,2] of every ``every``-th frame."""
    rows = [np.stack([np.full(len(range(0, len(ep), every)), i), np.arange(0, len(ep), every)], 1)
            for i, ep in enumerate(episodes)]
    return np.concatenate(rows) if rows else np.zeros((0, 2), int)


def gather(episodes: list[EpisodeData], labels: dict[int, torch.Tensor], rows: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
    frames = torch.stack([episodes[e].frames[t] for e, t in rows])
    target = torch.stack([labels[episodes[e].index][t] for e, t in rows]).long()
    return frames, target


def augment(frames: torch.Tensor, target: torch.Tensor, brightness: float, gen: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """Normalised float frames, each flipped left-right with its labels half the time, and brightened."""
    x = frames.float().div(255.0)
    flip = torch.rand(len(x), generator=gen) < 0.5
    x[flip], target = x[flip].flip(-1), target.clone()
    target[flip] = target[flip].flip(-1)
    scale = 1.0 + (torch.rand(len(x), 1, 1, 1, generator=gen) * 2 - 1) * brightness
    return (x * scale).clamp(0, 1).sub(0.5).div(0.25), target


@torch.no_grad()
def evaluate(net: HazardNet, episodes: list[EpisodeData], labels: dict[int, torch.Tensor], every: int,
             batch: int = 128) -> dict[str, float]:
    """Per road-user class: precision, recall and IoU of its cells (argmax; NaN where the class neither
    occurs nor is predicted), and their mean IoU over the classes that do."""
    net.eval()
    k = len(CLASSES)
    confusion = torch.zeros(k, k, dtype=torch.int64)  # [true, predicted]
    rows = sample_index(episodes, every)
    for a in range(0, len(rows), batch):
        frames, target = gather(episodes, labels, rows[a:a + batch])
        pred = net(frames).argmax(1)
        confusion += torch.bincount((target * k + pred).reshape(-1), minlength=k * k).reshape(k, k)
    out = {}
    for c in ROAD_USER_CLASSES:
        i = CLASSES.index(c)
        tp, fp, fn = confusion[i, i].item(), confusion[:, i].sum().item() - confusion[i, i].item(), \
            confusion[i].sum().item() - confusion[i, i].item()
        out[f"{c}_precision"] = tp / (tp + fp) if tp + fp else float("nan")
        out[f"{c}_recall"] = tp / (tp + fn) if tp + fn else float("nan")
        out[f"{c}_iou"] = tp / (tp + fp + fn) if tp + fp + fn else float("nan")
    ious = [out[f"{c}_iou"] for c in ROAD_USER_CLASSES if not math.isnan(out[f"{c}_iou"])]
    out["mean_iou"] = float(np.mean(ious)) if ious else 0.0  # over the classes present or predicted
    return out


def describe(scores: dict[str, float]) -> str:
    return ", ".join(f"{c} P {scores[f'{c}_precision']:.3f} R {scores[f'{c}_recall']:.3f} IoU {scores[f'{c}_iou']:.3f}"
                     for c in ROAD_USER_CLASSES)


def run(cfg: HazardTrainConfig, log=print) -> Path:
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    out = Path(cfg.out)
    last = prepare_out_dir(out, cfg.resume)
    net = HazardNet(HazardNetConfig(cfg.input_height, cfg.input_width))
    data = OfflineData(list(cfg.data), (cfg.input_height, cfg.input_width), seed=cfg.seed,
                       frame_splits=("train", "val", "test"))
    train_eps, val_eps, test_eps = data.split("train"), data.split("val"), data.split("test")
    if not train_eps or not val_eps:
        raise ValueError(f"the split has {len(train_eps)} train and {len(val_eps)} validation episodes: "
                         "it needs both (more episodes)")
    labels = load_labels(data, train_eps + val_eps + test_eps, net.config.grid)
    weights = class_weights([labels[ep.index] for ep in train_eps], num_classes=len(CLASSES))
    rows = sample_index(train_eps, cfg.frame_every)
    steps_per_epoch = math.ceil(len(rows) / cfg.batch_size)
    log(f"frames: train {len(rows)} in {len(train_eps)} episodes, val {sum(map(len, val_eps))} in {len(val_eps)}; "
        f"class weights {dict(zip(CLASSES, [round(w, 2) for w in weights.tolist()]))}")
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda step: 0.5 * (1 + math.cos(math.pi * min(step / (cfg.epochs * steps_per_epoch), 1.0))))
    start, best = 1, -math.inf
    if cfg.resume:
        doc = torch.load(last, map_location="cpu", weights_only=True)
        net.load_state_dict(doc["state_dict"])
        opt.load_state_dict(doc["optimizer"])
        sched.load_state_dict(doc["scheduler"])
        start, best = int(doc["epoch"]) + 1, float(doc["best"])
        log(f"resumed after epoch {doc['epoch']}")
    fields = ["epoch", "train_loss", "mean_iou"] + [f"{c}_{m}" for c in ROAD_USER_CLASSES
                                                    for m in ("precision", "recall", "iou")] + ["seconds"]
    csv = CsvLog(out / "log.csv", fields)
    csv.keep_until("epoch", start - 1)
    for epoch in range(start, cfg.epochs + 1):
        t0 = time.monotonic()
        gen = torch.Generator().manual_seed(cfg.seed * 1000 + epoch)
        order = rows[np.random.default_rng([cfg.seed, epoch]).permutation(len(rows))]
        net.train()
        total, batches = 0.0, 0
        for a in range(0, len(order), cfg.batch_size):
            frames, target = gather(train_eps, labels, order[a:a + cfg.batch_size])
            x, target = augment(frames, target, cfg.brightness, gen)
            loss = F.cross_entropy(net(x), target, weight=weights)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
            total, batches = total + loss.item(), batches + 1
            if batches % 200 == 0:
                log(f"  epoch {epoch}: {batches}/{steps_per_epoch} steps, loss {total / batches:.4f}, "
                    f"{time.monotonic() - t0:.0f} s")
        sc = evaluate(net, val_eps, labels, cfg.frame_every)
        seconds = time.monotonic() - t0
        log(f"epoch {epoch}/{cfg.epochs}: train loss {total / max(batches, 1):.4f}, val mean IoU "
            f"{sc['mean_iou']:.3f} ({describe(sc)}), {seconds:.0f} s")
        if sc["mean_iou"] > best:
            best = sc["mean_iou"]
            save_hazard_net(out / "best.pt", net, {"epoch": epoch, "val": sc, "train": as_dict(cfg)})
            if test_eps:
                log(f"  test split ({len(test_eps)} episodes): {describe(evaluate(net, test_eps, labels, cfg.frame_every))}")
        atomic_save({"state_dict": net.state_dict(), "optimizer": opt.state_dict(), "scheduler": sched.state_dict(),
                     "epoch": epoch, "best": best}, last)
        csv.append({"epoch": epoch, "train_loss": total / max(batches, 1), **sc, "seconds": seconds})
    return out / "best.pt"


def main(argv: Sequence[str] | None = None) -> int:
    return training_main(HazardTrainConfig, run, "python -m agents.hazard.train", __doc__, argv)


if __name__ == "__main__":
    sys.exit(main())
