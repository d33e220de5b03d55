"""A resumable training run's output directory and command line, shared by the small trainers
(``agents.brake.train``, ``agents.hazard.train``): ``OUT/last.pt`` after every epoch, ``--resume`` to go on."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agents.dataclass_cli import add_dataclass_arguments, build


@dataclass
class RunDirConfig:
    """What every small trainer's command line starts with: its data, its output and how it runs."""

    data: tuple[str, ...] = field(default=())
    """Dataset directories (``python -m vtg_gym.collect``), split 7:1:2 by episode each."""
    out: str = ""
    """Directory for last.pt, best.pt and log.csv."""
    epochs: int = 6
    """Passes over the training samples."""
    lr: float = 1e-3
    """Adam learning rate."""
    weight_decay: float = 1e-4
    """Adam's L2 weight decay."""
    seed: int = 0
    """Seed of the split, the initialisation and the sample order."""
    threads: int = 2
    """Torch threads."""
    resume: bool = False
    """Continue from OUT/last.pt (the same options)."""

    def __post_init__(self) -> None:
        if not self.data:
            raise ValueError("--data names at least one dataset directory")
        if not self.out:
            raise ValueError("--out names the directory for the checkpoints")
        for name in ("epochs", "threads"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if not self.lr > 0:
            raise ValueError(f"lr must be > 0, got {self.lr}")


def prepare_out_dir(out: str | os.PathLike, resume: bool) -> Path:
    """``out`` created, and the path of its ``last.pt``. FileExistsError if ``out`` holds files and
    ``resume`` is False; FileNotFoundError if ``resume`` finds no ``last.pt`` to continue."""
    out = Path(out)
    last = out / "last.pt"
    if out.exists() and any(out.iterdir()) and not resume:
        raise FileExistsError(f"{out} is not empty: pass --resume to continue it, or another --out")
    if resume and not last.is_file():
        raise FileNotFoundError(f"--resume: no {last} to continue")
    out.mkdir(parents=True, exist_ok=True)
    return last


def training_main(config_cls: type, run: Callable[[Any], Path], prog: str, doc: str | None,
                  argv: Sequence[str] | None = None) -> int:
    """Parse ``config_cls`` (a dataclass whose field docs are the ``--help``; the description is
    ``doc``'s second paragraph) from ``argv``, call ``run`` and print the best checkpoint; a bad option or
    directory is a message on stderr and exit status 2."""
    parser = argparse.ArgumentParser(prog=prog, description=(doc or "").split("\n\n")[1] if doc and "\n\n" in doc else doc)
    add_dataclass_arguments(parser, config_cls)
    cfg = build(config_cls, parser.parse_args(argv), parser)
    try:
        print(f"best: {run(cfg)}")
    except (FileExistsError, FileNotFoundError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0
