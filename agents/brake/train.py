"""Train the brake watch: ``python -m agents.brake.train --data DIR [DIR ...] --out DIR``.

The trunk is fixed, so each frame's final map is computed once and cached beside the dataset
(``DATASET/.cache/brake_maps_<key>/``, half precision, about 25 KB a frame at 64x144); the head then
trains on the moving samples of the train split (``agents.data.splits``: 7:1:2 by episode) with
cross-entropy, the brake samples weighted up to balance the classes. After each epoch the head is
scored on the validation split and written to ``OUT/last.pt`` (``--resume`` continues from it); the
epoch with the best validation average precision is ``OUT/best.pt``, its threshold the one of the
highest F1 on those episodes; that epoch is also scored on the test split at that threshold (printed).
``OUT/log.csv`` has a row per epoch.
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

from agents.brake.checkpoint import save_brake_net
from agents.brake.labels import HORIZON_S, MIN_SPEED_M_S, SPEED_RATIO, brake_labels
from agents.brake.model import BrakeNet, BrakeNetConfig
from agents.data.frames import as_tensor, cache_file, load_cached
from agents.data.offline import EpisodeData, OfflineData
from agents.dataclass_cli import as_dict
from agents.release import released
from agents.train.checkpoint import atomic_save, load_model, state_digest
from agents.train.csv_log import CsvLog
from agents.train.run_dir import RunDirConfig, prepare_out_dir, training_main

#: Brake samples weigh at most this many times a moving one without braking.
MAX_POS_WEIGHT = 20.0


@dataclass
class BrakeTrainConfig(RunDirConfig):
    """Train the brake watch on expert-labelled driving (``python -m vtg_gym.collect``)."""

    trunk: str = ""
    """A trained model whose frame encoder's trunk the watch keeps fixed ('' = the released frame planner,
    whose trunk the released VTGNet's branches share)."""
    batch_size: int = 256
    """Samples per step."""
    lag_steps: int = 4
    """The earlier frame is this many control steps (1/15 s) before the current one."""
    horizon_s: float = HORIZON_S
    """Label: the expert's planned speed this far ahead [s] ..."""
    speed_ratio: float = SPEED_RATIO
    """... is at most this share of the current speed: a brake sample."""

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("batch_size", "lag_steps"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")


@dataclass
class Samples:
    """The moving samples of some episodes: (episode position, step) pairs and their labels."""

    episode: np.ndarray   # [N] int: index into the episode list
    step: np.ndarray      # [N] int
    brake: np.ndarray     # [N] bool

    def __len__(self) -> int:
        return len(self.step)


def collect_samples(episodes: list[EpisodeData], cfg: BrakeTrainConfig) -> Samples:
    eps, steps, labels = [np.zeros(0, int)], [np.zeros(0, int)], [np.zeros(0, bool)]
    for i, ep in enumerate(episodes):
        if ep.plan is None:
            raise ValueError(f"episode {ep.index} has no expert plan: record it with python -m vtg_gym.collect")
        moving, brake = brake_labels(ep.plan, ep.speed, cfg.horizon_s, cfg.speed_ratio, MIN_SPEED_M_S)
        t = np.nonzero(moving)[0]
        eps.append(np.full(len(t), i))
        steps.append(t)
        labels.append(brake[t])
    return Samples(np.concatenate(eps), np.concatenate(steps), np.concatenate(labels))


def cache_maps(net: BrakeNet, data: OfflineData, log=print) -> dict[int, torch.Tensor]:
    """Every loaded episode's final trunk maps, half precision [T,1280,h,w], cached on disk."""
    c = net.config
    key = state_digest("brake_trunk", {"size": [c.input_height, c.input_width],
                                       "norm": net.image_norm.mean.tolist() + net.image_norm.std.tolist()},
                       net.trunk.state_dict())[:16]
    out, t0, frames = {}, time.monotonic(), 0
    loaded = [ep for ep in data.episodes if ep.frames is not None]
    for n, ep in enumerate(loaded, 1):
        def make(ep=ep) -> np.ndarray:
            with torch.no_grad():
                return torch.cat([net.maps(ep.frames[i:i + 128]).half() for i in range(0, len(ep.frames), 128)]).numpy()
        out[ep.index] = as_tensor(load_cached(cache_file(data.episode_file(ep.index), f"brake_maps_{key}"), make, mmap=True))
        frames += len(ep.frames)
        ep.frames = None
        if n % 20 == 0 or n == len(loaded):
            log(f"trunk maps: {n}/{len(loaded)} episodes, {frames} frames, {time.monotonic() - t0:.0f} s")
    return out


def gather(maps: dict[int, torch.Tensor], episodes: list[EpisodeData], s: Samples, rows: np.ndarray,
           lag: int) -> tuple[torch.Tensor, ...]:
    now, before, speed, command = [], [], [], []
    for e, t in zip(s.episode[rows], s.step[rows]):
        ep = episodes[e]
        m = maps[ep.index]
        now.append(m[t])
        before.append(m[max(t - lag, 0)])
        speed.append(ep.speed[t])
        command.append(ep.command[t])
    return (torch.stack(now), torch.stack(before), torch.tensor(np.array(speed)), torch.tensor(np.array(command)),
            torch.from_numpy(s.brake[rows].astype(np.float32)))


@torch.no_grad()
def predict(net: BrakeNet, maps, episodes, s: Samples, lag: int, batch: int = 1024) -> np.ndarray:
    """Brake probabilities [N] of every sample of ``s``."""
    net.eval()
    out = []
    for a in range(0, len(s), batch):
        now, before, speed, command, _ = gather(maps, episodes, s, np.arange(a, min(a + batch, len(s))), lag)
        out.append(torch.sigmoid(net.head(now, before, speed, command)).numpy())
    return np.concatenate(out) if out else np.zeros(0)


def scores(p: np.ndarray, y: np.ndarray) -> dict[str, float]:
    """Average precision, and the threshold of the highest F1 with its precision, recall and false alarms
    (the share of moving samples without braking that it flags)."""
    y = y.astype(bool)
    if not y.any() or y.all():
        raise ValueError("the validation split needs both brake and non-brake samples")
    order = np.argsort(-p, kind="stable")
    tp = np.cumsum(y[order])
    fp = np.cumsum(~y[order])
    precision, recall = tp / (tp + fp), tp / y.sum()
    ap = float(np.sum(precision[y[order]]) / y.sum())
    f1 = 2 * precision * recall / np.maximum(precision + recall, 1e-12)
    k = int(np.argmax(f1))
    ranked = p[order]
    below = ranked[k + 1] if k + 1 < len(ranked) else 0.0
    threshold = 0.5 * (ranked[k] + below)  # the alarm is p > threshold: the k + 1 highest, ties apart
    return {"average_precision": ap, "threshold": float(threshold), "f1": float(f1[k]),
            "precision": float(precision[k]), "recall": float(recall[k]),
            "false_alarm_rate": float(fp[k] / max((~y).sum(), 1)), "brake_share": float(y.mean())}


def run(cfg: BrakeTrainConfig, log=print) -> Path:
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    out = Path(cfg.out)
    last = prepare_out_dir(out, cfg.resume)
    source, _ = load_model(cfg.trunk or released("frame_planner"))
    net = BrakeNet(BrakeNetConfig(source.config.input_height, source.config.input_width,
                                  float(source.config.width_mult), lag_steps=cfg.lag_steps))
    net.take_trunk(source)
    net.freeze_trunk()
    del source
    data = OfflineData(list(cfg.data), (net.config.input_height, net.config.input_width), seed=cfg.seed,
                       frame_splits=("train", "val", "test"))
    maps = cache_maps(net, data, log)
    train_eps, val_eps, test_eps = data.split("train"), data.split("val"), data.split("test")
    train, val, test = (collect_samples(e, cfg) for e in (train_eps, val_eps, test_eps))
    for name, s in (("train", train), ("val", val)):
        if not s.brake.any() or s.brake.all():
            raise ValueError(f"the {name} split has {int(s.brake.sum())} brake samples of {len(s)} moving ones: "
                             "it needs both kinds (more episodes, or ones where the expert stops)")
    log(f"samples: train {len(train)} moving ({train.brake.mean():.1%} brake) in {len(train_eps)} episodes, "
        f"val {len(val)} ({val.brake.mean():.1%}) in {len(val_eps)}")
    pos_weight = torch.tensor(min(MAX_POS_WEIGHT, (~train.brake).sum() / max(train.brake.sum(), 1)))
    params = [p for p in net.parameters() if p.requires_grad]
    opt = torch.optim.Adam(params, lr=cfg.lr, weight_decay=cfg.weight_decay)
    start, best_ap = 1, -math.inf
    if cfg.resume:
        doc = torch.load(last, map_location="cpu", weights_only=True)
        net.load_state_dict(doc["state_dict"])
        opt.load_state_dict(doc["optimizer"])
        start, best_ap = int(doc["epoch"]) + 1, float(doc["best_ap"])
        log(f"resumed after epoch {doc['epoch']}")
    csv = CsvLog(out / "log.csv", ["epoch", "train_loss", "val_ap", "val_f1", "threshold", "precision", "recall",
                                   "false_alarm_rate", "seconds"])
    csv.keep_until("epoch", start - 1)
    for epoch in range(start, cfg.epochs + 1):
        t0 = time.monotonic()
        rng = np.random.default_rng([cfg.seed, epoch])
        order = rng.permutation(len(train))
        net.train()
        total, batches = 0.0, 0
        for a in range(0, len(order), cfg.batch_size):
            now, before, speed, command, y = gather(maps, train_eps, train, order[a:a + cfg.batch_size], cfg.lag_steps)
            loss = F.binary_cross_entropy_with_logits(net.head(now, before, speed, command), y, pos_weight=pos_weight)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            total, batches = total + loss.item(), batches + 1
        sc = scores(predict(net, maps, val_eps, val, cfg.lag_steps), val.brake)
        seconds = time.monotonic() - t0
        log(f"epoch {epoch}/{cfg.epochs}: train loss {total / max(batches, 1):.4f}, val AP {sc['average_precision']:.3f}, "
            f"F1 {sc['f1']:.3f} at {sc['threshold']:.3f} (precision {sc['precision']:.3f}, recall {sc['recall']:.3f}, "
            f"false alarms {sc['false_alarm_rate']:.2%}), {seconds:.0f} s")
        info = {"epoch": epoch, "val": sc, "train": as_dict(cfg)}
        if sc["average_precision"] > best_ap:
            best_ap = sc["average_precision"]
            save_brake_net(out / "best.pt", net, sc["threshold"], info)
        if sc["average_precision"] == best_ap and len(test) and test.brake.any() and not test.brake.all():
            p = predict(net, maps, test_eps, test, cfg.lag_steps)  # the held-out split, at val's threshold
            alarm = p > sc["threshold"]
            log(f"  test split ({len(test_eps)} episodes, {len(test)} moving samples): AP {scores(p, test.brake)['average_precision']:.3f}, "
                f"at the threshold precision {test.brake[alarm].mean() if alarm.any() else float('nan'):.3f}, "
                f"recall {alarm[test.brake].mean():.3f}, false alarms {alarm[~test.brake].mean():.2%}")
        atomic_save({"state_dict": net.state_dict(), "optimizer": opt.state_dict(), "epoch": epoch,
                     "best_ap": best_ap}, last)
        csv.append({"epoch": epoch, "train_loss": total / max(batches, 1), "val_ap": sc["average_precision"],
                   "val_f1": sc["f1"], "threshold": sc["threshold"], "precision": sc["precision"],
                   "recall": sc["recall"], "false_alarm_rate": sc["false_alarm_rate"], "seconds": seconds})
    return out / "best.pt"


def main(argv: Sequence[str] | None = None) -> int:
    return training_main(BrakeTrainConfig, run, "python -m agents.brake.train", __doc__, argv)


if __name__ == "__main__":
    sys.exit(main())
