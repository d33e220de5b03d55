"""The training command line: ``python -m agents.train --model NAME --data PATH --out DIR [...]``.

Every field below is a flag; its docstring is its ``--help``. The chosen model's own config fields
(input size, width multiplier, layer sizes) are added as flags too: see ``--model NAME --help``.
"""

from __future__ import annotations

import math

from dataclasses import dataclass, field
from typing import Literal

from agents import registry
from agents.data.frames import parse_size
from vtg_gym.strict import finite


def native_bf16() -> bool:
    """Whether this CPU computes bfloat16 natively (AMX tiles or AVX512-BF16)."""
    import torch

    cpu = torch.cpu
    checks = ("_is_amx_tile_supported", "_is_avx512_bf16_supported")
    return any(bool(getattr(cpu, name)()) for name in checks if hasattr(cpu, name))


@dataclass
class TrainConfig:
    """Train one model of the registry on a vtg_gym dataset (open loop)."""

    model: str = field(metadata={"choices": registry.names})
    """Model to train (from the registry)."""
    data: tuple[str, ...]
    """Dataset directories written by `python -m vtg_gym.collect` (or `python -m agents.data.synthetic`);
    several (the expert's data, DAgger rounds) train as one, each split 7:1:2 on its own."""
    out: str
    """Run directory: best.pt, last.pt, log.csv, steps.csv, run.json."""
    epochs: int = 30
    """Maximum number of epochs (passes over the training samples)."""
    batch_size: int = 36
    """Most samples per optimiser step (whole clips are packed). Each batch holds one command: each
    branch trains on its own data, as the authors' script (the paper: 15 random samples)."""
    clip_len: int = 12
    """Most samples per contiguous clip; a batch packs about batch_size / clip_len clips from different
    places (1: fully random samples, no frame sharing; longer: more sharing, less diverse batches)."""
    sample_stride: int = 2
    """Steps between consecutive samples of a clip (2: neighbours share 11 of 12 frames)."""
    shared_frames: bool = True
    """Compute each distinct frame's CNN features once per batch (off: every window on its own)."""
    lr: float = 1e-4
    """Adam learning rate (the paper: 1e-4)."""
    lr_schedule: Literal["constant", "cosine"] = "constant"
    """constant: --lr throughout (the paper). cosine: from --lr down to --lr-min-ratio x --lr over the
    run's --epochs, set before every optimiser step (Loshchilov & Hutter 2017, no restarts); on
    --resume a changed --epochs stretches the rest of the curve."""
    lr_min_ratio: float = 0.05
    """With --lr-schedule cosine: the last learning rate as a share of --lr."""
    weight_decay: float = 0.0
    """Adam L2 weight decay (the paper: none)."""
    zero_init_heads: bool = False
    """Trajectory models: start the last Linear of every output head at zero, so training starts from
    the mean trajectory of the training data (a smooth profile) rather than from random outputs."""
    patience: int = 5
    """Early stopping: epochs without a lower validation loss before training stops."""
    seed: int = 0
    """Seed of the split, the initial weights, the batch order and dropout."""
    split: tuple[float, float, float] = (0.7, 0.1, 0.2)
    """Train, validation, test ratios, by episode (stratified by weather)."""
    max_steps: int = 0
    """Stop after this many optimiser steps in total (0: no limit)."""
    image_stats: Literal["data", "imagenet"] = "data"
    """Image normalisation: channel mean/std of the training frames, or ImageNet's (for pretrained weights)."""
    output_stats: bool = True
    """Trajectory models: heads predict standardised outputs, scaled back to m and m/s with training
    statistics stored in the model (off: raw outputs, as the authors' release). The loss is in m, m/s."""
    pretrained_backbone: str = ""
    """File with torchvision MobileNet-V2 weights to start every frame encoder from ('' = from scratch)."""
    labels: Literal["plan", "future"] = "plan"
    """Trajectory labels: the expert's plan recorded at every step (`expert_plan`; every step is a
    sample, perturbed and DAgger steps included), or the future actually driven (the paper's; steps
    whose future overlaps a perturbation are left out). Episodes without plans fall back to the future."""
    beta_nll: float = 0.0
    """Models with uncertainty: weight each output's loss by sigma^(2 beta) held fixed (beta-NLL, Seitzer
    et al. 2022; 0 = the paper's loss, 1 = the trajectory learns as under squared error while sigma
    still learns its error). The plain loss lets a large sigma explain away the rare hard samples."""
    history_dropout: float = 0.0
    """Trajectory models: the share of training samples whose past motion is replaced by straight
    driving at the current speed (the copycat problem, Wen et al. 2020: a model fed its own past
    motion learns to repeat it, and never learns from the image to correct a drift)."""
    stop_oversample: int = 1
    """Trajectory models: each training sample where the vehicle moves and its label stops (the
    expert brakes to rest within 3 s, for the car ahead, a pedestrian or a red light;
    agents/trajectory/stops.py) is drawn this many times an epoch (1: as often as any other).
    Such stops are about an eighth of the training samples."""
    turn_oversample: int = 1
    """Every model: each training sample in a turn or the 3 s after one (the command is left or
    right, or was within 3 s; vtg_gym/routing/route_parts.py, the parts of experiments.failure_place) is
    drawn this many times an epoch (1: as often as any other; the training log counts them). On the
    benchmark's routes the turns hold about 30% of the route driven and the 3 s after them 18%, and on
    its Empty tasks the released VTGNet and CILRS++ fail 2.8 and 5.9 times as often per km in those 3 s
    as on the straight (experiments/results/failure_place)."""
    init_encoder: str = ""
    """Checkpoint of a model with a frame encoder (a `frame_planner`) to start every frame encoder
    from, with its image normalisation ('' = from scratch or --pretrained-backbone)."""
    init_weights: str = ""
    """Checkpoint of this same model (a run's best.pt, or a released one such as
    agents/checkpoints/vtgnet.pt) to start every weight from, its image, motion and output
    normalisations included: fine-tuning, e.g. on a new DAgger round. The model's options come from
    the checkpoint ('' = a new model)."""
    init_input_size: str = ""
    """With --init-weights: fine-tune at this input size HxW [px] (e.g. 88x200, the camera's own)
    instead of the checkpoint's; the MobileNet-V2 trunk is convolutional and globally pooled, so the
    same weights apply at any size ('' = the checkpoint's)."""
    init_trunk: str = ""
    """With --init-weights: then replace every frame encoder's MobileNet-V2 trunk (not its projection)
    and the image normalisation by those of this checkpoint's one frame encoder: e.g. a frame planner
    fine-tuned at the --init-input-size, whose trunk has learnt that scale ('' = keep the checkpoint's)."""
    freeze_trunk: bool = False
    """Trajectory models: keep the MobileNet-V2 trunks fixed (with --init-encoder or --init-weights): each frame's pooled
    features are computed once and cached, and only the projections and generators train."""
    frozen_trunk_bn: bool = False
    """Trajectory models with a trainable trunk (no --freeze-trunk), started from --init-weights or
    --init-encoder: the trunks' batch norms stay in eval mode, normalising with the running statistics the
    checkpoint brought, while the convolutions and the norms' scale and shift train. A batch of clips
    shows each command branch a few dozen frames of one or two clips, whose statistics are not the
    data's (the frozen batch norm of detection fine-tuning, Wu and He 2018)."""
    fast_cpu: Literal["auto", "on", "off"] = "auto"
    """Run the CNN trunk under bfloat16 autocast in channels-last layout: faster on CPUs with native
    bf16 (AMX or AVX512-BF16), several times slower where bf16 is emulated (AVX2); auto: on only where
    the CPU has native bf16 (see experiments/bench_training.py)."""
    recovery_margin_s: float = 2.0
    """cilrs only: steps within this many seconds after a perturbation are recovery, left out [s]."""
    threads: int = 0
    """torch CPU threads (0: torch's default)."""
    device: Literal["auto", "cpu", "cuda"] = "cpu"
    """Where the model trains: cpu, cuda, or auto (CUDA when torch sees a GPU). Batches are built on
    the CPU and moved per step; checkpoints are written on the CPU either way (agents/train/device.py)."""
    amp: bool = False
    """Mixed precision on CUDA: the forward pass under bfloat16 autocast (needs --device cuda or auto on
    a GPU; on the CPU see --fast-cpu)."""
    checkpoint_every_s: float = 300.0
    """Also write last.pt mid-epoch every this many seconds, so an interruption loses little [s]."""
    keep_epochs: bool = False
    """Also keep each finished epoch's model as epoch_N.pt (N from 1), to choose among them closed loop
    (experiments/select_checkpoint.py): a lower validation loss need not drive better."""
    resume: bool = False
    """Continue the run in --out from its last.pt (model, optimiser, position in the epoch)."""
    progress: bool = True
    """Show a progress bar."""

    def lr_at(self, progress: float) -> float:
        """The learning rate at ``progress`` epochs into the run (see ``lr_schedule``)."""
        if self.lr_schedule == "constant":
            return self.lr
        low = self.lr * self.lr_min_ratio
        frac = min(max(progress / max(self.epochs, 1), 0.0), 1.0)
        return low + 0.5 * (self.lr - low) * (1.0 + math.cos(math.pi * frac))

    @property
    def use_fast_cpu(self) -> bool:
        """Whether ``fast_cpu`` is on here (``auto`` asks the CPU)."""
        return self.fast_cpu == "on" or (self.fast_cpu == "auto" and native_bf16())

    def __post_init__(self) -> None:
        if isinstance(self.fast_cpu, bool):
            self.fast_cpu = "on" if self.fast_cpu else "off"
        from agents.train.device import DEVICES

        if self.device not in DEVICES:
            raise ValueError(f"unknown --device {self.device!r}; valid choices are {list(DEVICES)}")
        if self.fast_cpu not in ("auto", "on", "off"):
            raise ValueError(f"--fast-cpu must be auto, on or off, got {self.fast_cpu!r}")
        if isinstance(self.data, str):
            self.data = (self.data,)
        self.data = tuple(self.data)
        if not self.data:
            raise ValueError("--data needs at least one dataset directory")
        for name in ("lr", "lr_min_ratio", "weight_decay", "beta_nll", "history_dropout", "recovery_margin_s",
                     "checkpoint_every_s"):  # NaN and inf pass every range check below
            finite(getattr(self, name), f"--{name.replace('_', '-')}")
        for ratio in self.split:
            finite(ratio, "--split")
        if self.lr_schedule not in ("constant", "cosine"):
            raise ValueError(f"--lr-schedule must be constant or cosine, got {self.lr_schedule!r}")
        if not 0.0 <= self.lr_min_ratio <= 1.0:
            raise ValueError(f"--lr-min-ratio must be in [0, 1], got {self.lr_min_ratio}")
        if not 0.0 <= self.beta_nll <= 1.0:
            raise ValueError(f"--beta-nll must be in [0, 1], got {self.beta_nll}")
        if not 0.0 <= self.history_dropout <= 1.0:
            raise ValueError(f"--history-dropout must be in [0, 1], got {self.history_dropout}")
        if self.freeze_trunk and not (self.init_encoder or self.init_weights):
            raise ValueError("--freeze-trunk needs --init-encoder or --init-weights (a frozen random trunk "
                             "learns nothing)")
        if self.frozen_trunk_bn:
            if self.freeze_trunk:
                raise ValueError("--frozen-trunk-bn keeps a trainable trunk's batch norms fixed; --freeze-trunk already "
                                 "fixes the whole trunk: give one of them")
            if not (self.init_encoder or self.init_weights):
                raise ValueError("--frozen-trunk-bn keeps the batch-norm statistics a checkpoint brought; give "
                                 "--init-weights or --init-encoder (a new trunk has none to keep)")
        if self.init_input_size:
            if not self.init_weights:
                raise ValueError("--init-input-size resizes the input of an --init-weights checkpoint; give --init-weights "
                                 "(a new model takes its size from --input-height / --input-width)")
            parse_size(self.init_input_size, "--init-input-size")
        if self.init_trunk and not self.init_weights:
            raise ValueError("--init-trunk replaces the trunks of an --init-weights checkpoint; give --init-weights "
                             "(a new model starts its whole frame encoders with --init-encoder)")
        if self.init_weights:
            clash = [flag for flag, on in (("--init-encoder", self.init_encoder), ("--zero-init-heads", self.zero_init_heads),
                                           ("--pretrained-backbone", self.pretrained_backbone)) if on]
            if clash:
                raise ValueError(f"--init-weights starts every weight from its checkpoint; drop {', '.join(clash)}")
        valid = registry.names()
        if self.model not in valid:
            raise ValueError(f"unknown model {self.model!r}; valid models: {', '.join(valid)}")
        for name in ("epochs", "batch_size", "clip_len", "sample_stride", "stop_oversample", "turn_oversample"):
            if getattr(self, name) < 1:
                raise ValueError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(self, name)}")
        task = registry.get(self.model).task
        if (self.freeze_trunk or self.frozen_trunk_bn) and task != "trajectory":
            flag = "--freeze-trunk" if self.freeze_trunk else "--frozen-trunk-bn"
            raise ValueError(f"{flag} applies to the trunks of trajectory models; {self.model} is a {task} model")
        if self.stop_oversample > 1 and task != "trajectory":
            raise ValueError(f"--stop-oversample draws trajectory labels' stops; {self.model} is a {task} model "
                             "(--turn-oversample serves every model)")
        if self.batch_size < 2:
            raise ValueError("--batch-size must be >= 2 (batch norm needs two samples per branch)")
        if self.lr <= 0:
            raise ValueError(f"--lr must be positive, got {self.lr}")
        if self.weight_decay < 0:
            raise ValueError(f"--weight-decay must be >= 0, got {self.weight_decay}")
        if self.patience < 1 or self.max_steps < 0 or self.threads < 0:
            raise ValueError("--patience must be >= 1, --max-steps and --threads >= 0")
        if len(self.split) != 3 or min(self.split) < 0 or self.split[0] <= 0:
            raise ValueError(f"--split needs three non-negative ratios with train > 0, got {self.split}")
        if self.recovery_margin_s < 0 or self.checkpoint_every_s <= 0:
            raise ValueError("--recovery-margin-s must be >= 0 and --checkpoint-every-s > 0")
