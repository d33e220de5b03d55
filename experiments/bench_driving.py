"""VTGNet's decision time per control step: the driving planners against a naive 12-frame pass.

    python -m experiments.bench_driving [--checkpoint PATH] [--steps 300] [--threads 1]

Three planners see the same stream of camera frames, poses and commands (a straight drive with a
command switch every 60 steps), in turn at each step:

* ``naive 12-frame``: the model's forward on the whole window every step
  (``model(images[1,12,3,H,W], motions, command)``: 12 CNN passes);
* ``rolling buffer``: ``agents.driving.TrajectoryPlanner`` on the model itself: the newest frame's
  CNN pass only, the rest from its buffer;
* ``fused``: the same planner on ``agents.driving.fused_vtgnet.FusedVTGNet`` (what the driving agent
  uses for VTGNet): batch norms folded, affine chains composed, the LSTM's per-frame input
  projection kept in the buffer, oneDNN-fused TorchScript.

Their plans are checked to agree. Prints each planner's median and 95th-percentile time per step,
the CNN frames encoded per step, the largest plan difference, and each planner's speedup over the
naive pass, ending with ``fused speedup: <r>x``. The default model is the released VTGNet
(``agents/checkpoints/vtgnet.pt``), else a fresh one at the released size.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch

from agents.data.frames import to_model_frames
from agents.dataclass_cli import parse
from agents.driving import MotionHistory, TrajectoryPlanner
from agents.driving.fused_vtgnet import can_fuse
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

    if cfg.checkpoint:
        return load_model(cfg.checkpoint)[0], cfg.checkpoint
    if RELEASED["vtgnet"].is_file():
        return load_model(RELEASED["vtgnet"])[0], "the released VTGNet (agents/checkpoints/vtgnet.pt)"
    from agents.vtgnet import VTGNet, VTGNetConfig

    torch.manual_seed(cfg.seed)
    return VTGNet(VTGNetConfig(input_height=64, input_width=144)).eval(), "a fresh VTGNet (64x144, width 0.5)"


def run(cfg: BenchDrivingConfig) -> float:
    torch.set_num_threads(cfg.threads)
    torch.set_flush_denormal(True)
    model, what = load(cfg)
    fused = TrajectoryPlanner(model, fused=True) if can_fuse(model) else None
    for enc in model.modules():
        if hasattr(enc, "set_fast_cpu"):
            enc.set_fast_cpu(cfg.fast_cpu)
    h, w = model.config.input_height, model.config.input_width
    rng = np.random.default_rng(cfg.seed)
    images = rng.integers(0, 256, (cfg.steps, 88, 200, 3), dtype=np.uint8)
    commands = [(k // 60) % 3 for k in range(cfg.steps)]
    planners = {"rolling buffer": TrajectoryPlanner(model)}
    if fused is not None:
        planners["fused"] = fused
    for p in planners.values():
        p.reset()
    history = MotionHistory()
    frames: list[torch.Tensor] = []
    times: dict[str, list[float]] = {"naive 12-frame": [], **{name: [] for name in planners}}
    worst = {name: 0.0 for name in planners}
    with torch.no_grad():
        for k in range(cfg.steps):
            x, yaw, v = 0.5 * k, 0.0, 7.5
            plans = {}
            for name, planner in planners.items():
                t0 = time.perf_counter()
                plans[name] = planner.step(images[k], x, 0.0, yaw, v, commands[k])
                times[name].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            frames.append(to_model_frames(images[k:k + 1], h, w)[0])
            history.push(x, 0.0, yaw, v)
            idx = [max(len(frames) - 1 + off, 0) for off in PAST_OFFSETS]
            window = torch.stack([frames[i] for i in idx]).unsqueeze(0)
            motions = torch.from_numpy(history.window()).unsqueeze(0)
            slow = model(window, motions, torch.tensor([commands[k]]))
            times["naive 12-frame"].append(time.perf_counter() - t0)
            for name, out in plans.items():
                worst[name] = max(worst[name], float((out.trajectory - slow.trajectory).abs().max()))
            if len(frames) > 23:
                frames.pop(0)
    print(f"model: {what}; input {h}x{w}; {cfg.threads} thread(s); fast_cpu={cfg.fast_cpu} (rolling buffer "
          f"and naive); {cfg.steps} steps")
    if fused is None:
        print("fused: not available for this model (only the full VTGNet is fused)")
    med = {}
    for name, ts in times.items():
        ts_ms = 1000 * np.asarray(ts[5:])
        med[name] = float(np.median(ts_ms))
        print(f"{name:>15}: median {med[name]:6.2f} ms/step, p95 {np.percentile(ts_ms, 95):6.2f} ms/step")
    for name, planner in planners.items():
        print(f"{name}: {planner.features.encoded_frames / cfg.steps:.2f} CNN frames per step (naive 12); "
              f"largest plan difference from the naive pass {worst[name]:.2e} m")
    ratio = 0.0
    for name in planners:
        ratio = med["naive 12-frame"] / med[name]
        print(f"{name} speedup: {ratio:.2f}x")
    return ratio


def main(argv: list[str] | None = None) -> None:
    run(parse(BenchDrivingConfig, argv, prog="python -m experiments.bench_driving"))


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
