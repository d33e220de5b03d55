"""Model size: parameter counts of every registered model and the per-frame CNN cost, at the CPU
default size (88x200, width 0.5) and the paper's (224x224, width 1.0).

    python -m experiments.model_size [--fast]

Per-frame CNN cost: MACs of one frame through a branch's frame encoder (MobileNet-V2 + FC to 512),
and measured milliseconds per frame for inference (eval, batch 32) and for a training step's forward
and backward (batch 32), in this process.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import torch

from agents import registry
from agents.dataclass_cli import parse
from agents.nn.cost import count_macs
from agents.nn.frame_encoder import FrameEncoder, FrameEncoderConfig

SIZES = {"default (88x200, width 0.5)": dict(input_height=88, input_width=200, width_mult=0.5),
         "paper (224x224, width 1.0)": dict(input_height=224, input_width=224, width_mult=1.0)}


@dataclass
class SizeConfig:
    """Parameter counts and per-frame CNN cost."""

    fast: bool = False
    """Time one repetition instead of three."""
    threads: int = 0
    """torch threads (0: torch's default)."""


def _time_frames(enc: FrameEncoder, h: int, w: int, train: bool, reps: int) -> float:
    x = torch.randn(32, 3, h, w)
    best = float("inf")
    for _ in range(reps + 1):  # the first run warms up
        enc.train(train)
        t0 = time.perf_counter()
        if train:
            enc(x).sum().backward()
        else:
            with torch.no_grad():
                enc(x)
        best = min(best, time.perf_counter() - t0)
    return 1000 * best / 32


def main(argv: list[str] | None = None) -> None:
    cfg = parse(SizeConfig, argv, prog="python -m experiments.model_size")
    torch.set_flush_denormal(True)
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    reps = 1 if cfg.fast else 3
    lines = ["| model | parameters, default size | parameters, paper size |", "|---|---|---|"]
    for name in registry.names():
        spec = registry.get(name)
        counts = [sum(p.numel() for p in spec.make(spec.config_cls(**s)).parameters()) for s in SIZES.values()]
        lines.append(f"| {name} | {counts[0] / 1e6:.2f} M | {counts[1] / 1e6:.2f} M |")
    lines += ["", "| size | encoder params | MACs per frame | inference ms/frame | training ms/frame |",
              "|---|---|---|---|---|"]
    for label, s in SIZES.items():
        enc = FrameEncoder(FrameEncoderConfig(**s))
        macs = count_macs(enc, torch.zeros(1, 3, s["input_height"], s["input_width"]))
        params = sum(p.numel() for p in enc.parameters())
        inf = _time_frames(enc, s["input_height"], s["input_width"], False, reps)
        tr = _time_frames(enc, s["input_height"], s["input_width"], True, reps)
        lines.append(f"| {label} | {params / 1e6:.2f} M | {macs / 1e6:.1f} M | {inf:.1f} | {tr:.1f} |")
    lines.append(f"\n({torch.get_num_threads()} torch threads; each command branch has its own encoder: "
                 "one branch runs per sample)")
    print("\n".join(lines))


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
