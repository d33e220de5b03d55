"""Training speed of one trajectory model in four ways, on the same batches, in one process.

    python -m experiments.bench_training [--fast] [--data DIR]

* ``per-window``: each batch expanded to [B,12,3,H,W], the CNN runs on every window's 12 frames (fp32);
* ``shared-frame``: the CNN runs once per distinct frame of the batch (fp32): the plain training path;
* ``shared+fast-cpu``: the same with the trunk under bfloat16 autocast in channels-last (``--fast-cpu``);
* ``frozen-trunk``: the trunk fixed (``--init-encoder ... --freeze-trunk``): each frame's pooled
  features are computed once per run and cached, only the projections and generators train.

Rounds alternate the modes so drift in machine speed hits all. Samples/s include building the batch;
ratios use each mode's median step time (robust to other processes on a shared machine) against the
plain fp32 path. The frozen trunk's one-off feature caching is timed separately. The last lines are
``shared-frame speedup: <r>x`` (vs per-window) and ``<mode> vs shared-frame fp32: <r>x``.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from agents import registry
from agents.data.offline import OfflineData
from agents.data.synthetic import SyntheticConfig, write_fixture
from agents.dataclass_cli import parse
from agents.train.config import TrainConfig
from agents.train.tasks import TrajectoryTask


@dataclass
class BenchConfig:
    """Measure training samples/s with and without shared-frame batching."""

    fast: bool = False
    """Few rounds (about a minute); the default runs more rounds for a steadier ratio."""
    data: str = ""
    """Dataset to draw batches from ('' = a synthetic fixture at the model's input size)."""
    model: str = "vtgnet"
    """Registry name of the trajectory model to train."""
    batch_size: int = 36
    """Samples per batch (as the trainer's --batch-size)."""
    clip_len: int = 12
    """Samples per clip (as the trainer's --clip-len)."""
    sample_stride: int = 2
    """Steps between samples of a clip (as the trainer's --sample-stride)."""
    input_height: int = 88
    """Network input height [px]."""
    input_width: int = 200
    """Network input width [px]."""
    width_mult: float = 0.5
    """MobileNet-V2 width multiplier."""
    rounds: int = 0
    """Measured rounds per mode, each a few steps (0: 2 with --fast, 6 otherwise)."""
    threads: int = 0
    """torch threads (0: torch's default)."""
    seed: int = 0
    """Seed of the fixture, the weights and the batch order."""


def run(cfg: BenchConfig) -> float:
    torch.set_flush_denormal(True)
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    spec = registry.get(cfg.model)
    if spec.task != "trajectory":
        raise SystemExit(f"{cfg.model} is not a trajectory model")
    tmp = None
    data_path = cfg.data
    if not data_path:
        tmp = tempfile.TemporaryDirectory(prefix="bench_fixture_")
        data_path = str(Path(tmp.name) / "fixture")
        write_fixture(SyntheticConfig(out=data_path, episodes=4, steps=240, height=cfg.input_height,
                                      width=cfg.input_width, seed=cfg.seed))
    torch.manual_seed(cfg.seed)
    model_cfg = spec.config_cls(input_height=cfg.input_height, input_width=cfg.input_width, width_mult=cfg.width_mult)
    model = spec.make(model_cfg)
    for branch in model.branches[1:]:  # one trunk in every branch, as --init-encoder leaves them
        branch.encoder.trunk.load_state_dict(model.branches[0].encoder.trunk.state_dict())
    data = OfflineData(data_path, (cfg.input_height, cfg.input_width), ratios=(1, 0, 0), seed=cfg.seed,
                       frame_splits=("train",))
    frozen_data = OfflineData(data_path, (cfg.input_height, cfg.input_width), ratios=(1, 0, 0), seed=cfg.seed,
                              frame_splits=("train",))
    base = dict(model=cfg.model, data=data_path, out="unused", batch_size=cfg.batch_size, clip_len=cfg.clip_len,
                sample_stride=cfg.sample_stride, seed=cfg.seed, fast_cpu="off")
    modes = {
        "shared-frame": TrajectoryTask(TrainConfig(**base), spec.samples),
        "per-window": TrajectoryTask(TrainConfig(**base, shared_frames=False), spec.samples),
        "shared+fast-cpu": TrajectoryTask(TrainConfig(**{**base, "fast_cpu": "on"}), spec.samples),
        "frozen-trunk": TrajectoryTask(TrainConfig(**base, init_encoder="(the bench's shared trunk)",
                                                   freeze_trunk=True), spec.samples),
    }
    modes["shared-frame"].fit_normalizers(model, data)
    encoders = [b.encoder for b in model.branches]
    t0 = time.perf_counter()
    modes["frozen-trunk"].prepare(model, frozen_data, log=lambda *_: None)
    cache_s = time.perf_counter() - t0
    cached = sum(len(ep.pooled) for ep in frozen_data.episodes if ep.pooled is not None)
    for enc in encoders:
        enc.trunk.requires_grad_(True)  # prepare() froze them; the other modes train them
    plan = [b for b in modes["shared-frame"].plan(data, "train", 0) if sum(len(c) for c in b) >= cfg.batch_size * 3 // 4]
    if not plan:
        raise SystemExit("no batches of at least 3/4 batch_size in the data")
    opt = torch.optim.Adam(model.parameters(), lr=1e-4, fused=True)
    model.train()
    rounds = cfg.rounds or (2 if cfg.fast else 6)
    steps_per_round = 2
    rng = np.random.default_rng(cfg.seed)
    rates_per_step: dict[str, list[float]] = {m: [] for m in modes}
    samples = {m: 0 for m in modes}
    seconds = {m: 0.0 for m in modes}
    frames = {m: 0 for m in modes}

    def step(task, item) -> tuple[int, int]:
        frozen = task.cfg.freeze_trunk
        for enc in encoders:
            enc.set_fast_cpu(task.cfg.use_fast_cpu)
            enc.trunk.requires_grad_(not frozen)
        task.train_mode(model)
        batch = task.batch(frozen_data if frozen else data, item)
        loss = task.loss(model, batch)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        cnn = 0 if frozen else (batch.frames.shape[0] if task.cfg.shared_frames else batch.frame_index.numel())
        return len(batch), cnn

    for task in modes.values():  # warm-up: allocator, kernels
        step(task, plan[0])
    for r in range(rounds):
        items = [plan[int(i)] for i in rng.integers(len(plan), size=steps_per_round)]
        order = list(modes.items()) if r % 2 == 0 else list(reversed(modes.items()))
        for name, task in order:  # both modes on the same batches, in alternating order
            for item in items:
                t0 = time.perf_counter()
                n, f = step(task, item)
                dt = time.perf_counter() - t0
                rates_per_step[name].append(n / dt)
                samples[name] += n
                seconds[name] += dt
                frames[name] += f
    # The median step rate resists other processes' bursts on a shared machine; totals are shown too.
    rates = {}
    for name in modes:
        rates[name] = float(np.median(rates_per_step[name]))
        print(f"{name:>13}: {rates[name]:7.2f} samples/s (median step)  {samples[name] / seconds[name]:7.2f} "
              f"samples/s (total)  {frames[name] / samples[name]:5.2f} CNN frames per sample, "
              f"{len(rates_per_step[name])} steps")
    print(f"model {cfg.model}, input {cfg.input_height}x{cfg.input_width}, width {cfg.width_mult}, "
          f"batch {cfg.batch_size} = clips of {cfg.clip_len} at stride {cfg.sample_stride}, "
          f"{torch.get_num_threads()} threads")
    print(f"frozen trunk: features of {cached} frames cached once in {cache_s:.1f} s "
          f"({cached / max(cache_s, 1e-9):.0f} frames/s)")
    ratio = rates["shared-frame"] / rates["per-window"]
    print(f"shared-frame speedup: {ratio:.2f}x")
    for name in ("shared+fast-cpu", "frozen-trunk"):
        print(f"{name} vs shared-frame fp32: {rates[name] / rates['shared-frame']:.2f}x")
    if tmp is not None:
        tmp.cleanup()
    return ratio


def main(argv: list[str] | None = None) -> None:
    run(parse(BenchConfig, argv, prog="python -m experiments.bench_training"))


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
