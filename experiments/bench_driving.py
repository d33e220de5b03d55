"""VTGNet's decision time per control step: the rolling feature buffer against a naive 12-frame pass.

    python -m experiments.bench_driving [--checkpoint PATH] [--steps 300] [--threads 1]

Both planners see the same stream of camera frames, poses and commands (a straight drive with a
command switch every 60 steps); the naive one re-encodes all 12 frames of the window every step
(``model(images[1,12,3,H,W], motions, command)``), the driving planner (``agents.driving``) encodes the
newest frame only. Their plans are checked to agree. Prints the median and 95th-percentile time per
step of each, the CNN frames encoded per step, and ``rolling buffer speedup: <r>x``. The default model
is the released VTGNet (``agents/checkpoints/vtgnet.pt``), else a fresh one at the released size.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch

from agents.data.frames import to_model_frames
from agents.dataclass_cli import parse
from agents.driving import MotionHistory, TrajectoryPlanner
from agents.trajectory.spec import PAST_OFFSETS


@dataclass
class BenchDrivingConfig:
    """Time VTGNet's planning step on one core."""

    checkpoint: str = ""
    """Trajectory checkpoint ('' = the released VTGNet, or a fresh VTGNet at 64x144 if none is shipped)."""
    steps: int = 300
    """Control steps to time per planner."""
    threads: int = 1
    """torch threads (the benchmark's agents use 1)."""
    fast_cpu: bool = False
    """Run the CNN trunk under bfloat16 autocast in channels-last layout."""
    seed: int = 0
    """Seed of the frames and of a fresh model."""


def load(cfg: BenchDrivingConfig):
    from agents.release import RELEASED
    from agents.train.checkpoint import load_model

    path = cfg.checkpoint or (str(RELEASED["vtgnet"]) if RELEASED["vtgnet"].is_file() else "")
    if path:
        model, _ = load_model(path)
        return model, path
    from agents.vtgnet import VTGNet, VTGNetConfig

    torch.manual_seed(cfg.seed)
    return VTGNet(VTGNetConfig(input_height=64, input_width=144)).eval(), "a fresh VTGNet (64x144, width 0.5)"


def run(cfg: BenchDrivingConfig) -> float:
    torch.set_num_threads(cfg.threads)
    torch.set_flush_denormal(True)
    model, what = load(cfg)
    for enc in model.modules():
        if hasattr(enc, "set_fast_cpu"):
            enc.set_fast_cpu(cfg.fast_cpu)
    h, w = model.config.input_height, model.config.input_width
    rng = np.random.default_rng(cfg.seed)
    images = rng.integers(0, 256, (cfg.steps, 88, 200, 3), dtype=np.uint8)
    commands = [(k // 60) % 3 for k in range(cfg.steps)]
    planner = TrajectoryPlanner(model)
    planner.reset()
    history = MotionHistory()
    frames: list[torch.Tensor] = []
    times = {"rolling buffer": [], "naive 12-frame": []}
    worst = 0.0
    with torch.no_grad():
        for k in range(cfg.steps):
            x, yaw, v = 0.5 * k, 0.0, 7.5
            t0 = time.perf_counter()
            fast = planner.step(images[k], x, 0.0, yaw, v, commands[k])
            times["rolling buffer"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            frames.append(to_model_frames(images[k:k + 1], h, w)[0])
            history.push(x, 0.0, yaw, v)
            idx = [max(len(frames) - 1 + off, 0) for off in PAST_OFFSETS]
            window = torch.stack([frames[i] for i in idx]).unsqueeze(0)
            motions = torch.from_numpy(history.window()).unsqueeze(0)
            slow = model(window, motions, torch.tensor([commands[k]]))
            times["naive 12-frame"].append(time.perf_counter() - t0)
            worst = max(worst, float((fast.trajectory - slow.trajectory).abs().max()))
            if len(frames) > 23:
                frames.pop(0)
    print(f"model: {what}; input {h}x{w}; {cfg.threads} thread(s); fast_cpu={cfg.fast_cpu}; {cfg.steps} steps")
    med = {}
    for name, ts in times.items():
        ts_ms = 1000 * np.asarray(ts[5:])
        med[name] = float(np.median(ts_ms))
        print(f"{name:>15}: median {med[name]:6.2f} ms/step, p95 {np.percentile(ts_ms, 95):6.2f} ms/step")
    print(f"CNN frames per step: rolling buffer {planner.features.encoded_frames / cfg.steps:.2f}, naive 12")
    print(f"largest plan difference between the two: {worst:.2e} m")
    ratio = med["naive 12-frame"] / med["rolling buffer"]
    print(f"rolling buffer speedup: {ratio:.2f}x")
    return ratio


def main(argv: list[str] | None = None) -> None:
    run(parse(BenchDrivingConfig, argv, prog="python -m experiments.bench_driving"))


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
