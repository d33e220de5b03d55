"""The offline study's shared steps: the dataset, training each model once, and caching predictions.

Every experiment script takes the same options (``StudyConfig``) and calls ``ensure_trained`` and
``test_predictions`` for the models it needs, so running the scripts in any order trains each model
once. A model's run lives in ``OUT/models/NAME`` (resumable: an interrupted study continues where it
stopped); its test predictions in ``OUT/predictions/NAME.npz``, rebuilt when the checkpoint changes.

``--fast`` runs the whole pipeline in minutes for CI: without ``--data`` it writes a small synthetic
fixture, and it trains small models for a few dozen steps. Its numbers show that the code runs, not
the paper's findings; those need ``--data`` with at least 30 collected episodes and the full run.
"""

from __future__ import annotations

import csv
import dataclasses
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents import registry
from agents.data.offline import OfflineData
from agents.data.synthetic import SyntheticConfig, write_fixture
from agents.dataclass_cli import parse
from agents.evaluate import Predictions, predict
from agents.train.checkpoint import load_model, read_checkpoint
from agents.train.config import TrainConfig
from agents.train.loop import run_training

BASELINES = ("cnn_fc", "cnn_lstm", "cnnstate_fc", "vtgnet")
ABLATIONS = ("vtgnet", "m1", "m2", "m3")
DISPLAY = {"cnn_fc": "CNN-FC", "cnn_lstm": "CNN-LSTM", "cnnstate_fc": "CNNState-FC", "vtgnet": "VTGNet",
           "m1": "M1", "m2": "M2", "m3": "M3"}
#: --fast: small layers so a pipeline run takes minutes and small checkpoints (only fields a config has).
FAST_SIZES = {"input_height": 44, "input_width": 100, "width_mult": 0.25, "feature_dim": 64, "motion_dim": 32,
              "lstm_hidden": 64, "attention_widths": (128, 64, 32), "fc_widths": (128, 64), "head_hidden": 32}


@dataclass
class StudyConfig:
    """Options shared by the offline-study scripts (Tables II-III, Figs. 7-13)."""

    data: str = ""
    """Dataset from `python -m vtg_gym.collect` (at least 30 episodes); '' needs --fast (synthetic fixture)."""
    out: str = "runs/offline_study"
    """Study directory: models/, predictions/, and the tables and figures."""
    fast: bool = False
    """CI mode: synthetic fixture (without --data), small models, a few dozen steps."""
    epochs: int = 30
    """Maximum epochs per model (early stopping usually ends sooner)."""
    patience: int = 5
    """Early-stopping patience [epochs]."""
    max_steps: int = 0
    """Optimiser steps per model (0: no limit; --fast: 40)."""
    batch_size: int = 36
    """Batch size (samples)."""
    clip_len: int = 12
    """Samples per clip (see `python -m agents.train --help`)."""
    input_height: int = 88
    """Network input height [px] (paper: 224)."""
    input_width: int = 200
    """Network input width [px] (paper: 224)."""
    width_mult: float = 0.5
    """MobileNet-V2 width multiplier (paper: 1.0)."""
    seed: int = 0
    """Seed of the split, the weights and the batch order (the same for every model)."""
    zero_init_heads: bool = False
    """Start every model's output heads at zero (the training mean trajectory); see `agents.train --help`."""
    weight_decay: float = 0.0
    """Adam L2 weight decay, the same for every model."""
    threads: int = 0
    """torch threads (0: torch's default; 1 with --fast, whose tiny models gain nothing from more)."""
    progress: bool = True
    """Progress bars while training."""


def parse_study(argv: list[str] | None, prog: str, doc: str) -> StudyConfig:
    """Parse the study options; ``doc`` is the script's docstring, whose first paragraph is its --help."""
    return parse(StudyConfig, argv, prog=prog, description=" ".join(doc.split("\n\n")[0].split()))


def dataset_path(cfg: StudyConfig) -> str:
    """The dataset to use; with --fast and no --data, a synthetic fixture (written once)."""
    if cfg.data:
        return cfg.data
    if not cfg.fast:
        raise SystemExit("--data is required (a dataset from `python -m vtg_gym.collect`); "
                         "or pass --fast to run on a synthetic fixture")
    path = Path(cfg.out) / "fixture"
    return write_fixture(SyntheticConfig(out=str(path), episodes=10, steps=220, height=FAST_SIZES["input_height"],
                                         width=FAST_SIZES["input_width"], seed=cfg.seed))


def model_config(name: str, cfg: StudyConfig) -> Any:
    cls = registry.get(name).config_cls
    fields = {f.name for f in dataclasses.fields(cls) if f.init}
    sizes = dict(FAST_SIZES) if cfg.fast else {"input_height": cfg.input_height, "input_width": cfg.input_width,
                                                "width_mult": cfg.width_mult}
    return cls(**{k: v for k, v in sizes.items() if k in fields})


def run_dir(name: str, cfg: StudyConfig) -> Path:
    return Path(cfg.out) / "models" / name


def ensure_trained(name: str, cfg: StudyConfig) -> Path:
    """Train ``name`` unless its run has finished; resume an unfinished one. Returns best.pt."""
    out = run_dir(name, cfg)
    best = out / "best.pt"
    if (out / "result.json").exists() and best.exists():
        return best
    max_steps = cfg.max_steps or (40 if cfg.fast else 0)
    threads = cfg.threads or (1 if cfg.fast else 0)
    tc = TrainConfig(model=name, data=dataset_path(cfg), out=str(out), epochs=1 if cfg.fast else cfg.epochs,
                     patience=cfg.patience, max_steps=max_steps, batch_size=cfg.batch_size, clip_len=cfg.clip_len,
                     seed=cfg.seed, threads=threads, progress=cfg.progress, resume=True,
                     zero_init_heads=cfg.zero_init_heads, weight_decay=cfg.weight_decay)
    print(f"== training {name} in {out}")
    run_training(tc, model_config(name, cfg))
    return best


def open_data(cfg: StudyConfig, frame_splits: tuple[str, ...] = ()) -> OfflineData:
    size = ((FAST_SIZES["input_height"], FAST_SIZES["input_width"]) if cfg.fast
            else (cfg.input_height, cfg.input_width))
    return OfflineData(dataset_path(cfg), size, seed=cfg.seed, frame_splits=frame_splits)


def predictions_for(name: str, cfg: StudyConfig, data: OfflineData | None = None) -> Predictions:
    """Test-split predictions of ``name`` (trained first if needed; cached per checkpoint digest)."""
    best = ensure_trained(name, cfg)
    digest = read_checkpoint(best)["digest"]
    cache = Path(cfg.out) / "predictions" / f"{name}.npz"
    stamp = cache.with_suffix(".json")
    if cache.exists() and stamp.exists() and json.loads(stamp.read_text()).get("digest") == digest:
        return Predictions.load(cache)
    model, _ = load_model(best)
    data = data or open_data(cfg)
    pred = predict(model, data, "test", name)
    cache.parent.mkdir(parents=True, exist_ok=True)
    pred.save(cache)
    stamp.write_text(json.dumps({"digest": digest, "checkpoint": str(best)}))
    return pred


def training_summary(names: Sequence[str], cfg: StudyConfig) -> str:
    """A markdown table of each model's run: epochs, optimiser steps, best epoch, stop reason and
    training wall time (the sum of its epochs' times, validation excluded; resumed runs included)."""
    lines = ["| Model | parameters | epochs | steps | best epoch | stop | training time (min) | samples/s |",
             "|---|---|---|---|---|---|---|---|"]
    for n in names:
        out = run_dir(n, cfg)
        info = json.loads((out / "run.json").read_text()) if (out / "run.json").exists() else {}
        result = json.loads((out / "result.json").read_text()) if (out / "result.json").exists() else {}
        rows = []
        if (out / "log.csv").exists():
            with open(out / "log.csv") as f:
                rows = list(csv.DictReader(f))
        seconds = sum(float(r["epoch_s"]) for r in rows)
        rate = float(np.mean([float(r["samples_per_s"]) for r in rows])) if rows else float("nan")
        lines.append(f"| {DISPLAY.get(n, n)} | {info.get('parameters', 0) / 1e6:.2f} M | "
                     f"{float(rows[-1]['epoch']) if rows else 0:g} | {result.get('steps', '-')} | "
                     f"{result.get('best_epoch', -2) + 1} | {result.get('stop_reason', '-')} | "
                     f"{seconds / 60:.1f} | {rate:.1f} |")
    return "\n".join(lines)


def dataset_summary(data: OfflineData) -> str:
    """Episodes, frames and trajectory samples (future clean of noise) per split."""
    lines = ["| split | episodes | frames | trajectory samples |", "|---|---|---|---|"]
    tot = [0, 0, 0]
    for s in ("train", "val", "test"):
        eps = data.split(s)
        row = [len(eps), sum(len(ep) for ep in eps), sum(int(ep.windows.valid.sum()) for ep in eps)]
        tot = [a + b for a, b in zip(tot, row)]
        lines.append(f"| {s} | " + " | ".join(str(v) for v in row) + " |")
    lines.append("| all | " + " | ".join(str(v) for v in tot) + " |")
    return "\n".join(lines)


def study_options(cfg: StudyConfig) -> str:
    """The options that shaped training as it ran (``--fast`` replaced), one line (for table headers)."""
    keys = ("input_height", "input_width", "width_mult", "epochs", "patience", "max_steps", "batch_size",
            "clip_len", "seed", "zero_init_heads", "weight_decay")
    used = {k: getattr(cfg, k) for k in keys}
    if cfg.fast:  # what ensure_trained and model_config use instead
        used.update({k: v for k, v in FAST_SIZES.items() if k in used}, epochs=1, max_steps=cfg.max_steps or 40)
    text = ", ".join(f"{k}={v}" for k, v in used.items())
    return text + (f"; --fast: synthetic fixture, model sizes {FAST_SIZES}" if cfg.fast else "")


def write(cfg: StudyConfig, name: str, text: str) -> Path:
    path = Path(cfg.out) / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    print(f"wrote {path}")
    return path


def save_figure(fig, path: Path, dpi: int = 130) -> Path:
    """Lay out, write and close a matplotlib figure."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    print(f"wrote {path}")
    return path
