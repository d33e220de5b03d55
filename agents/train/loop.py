"""The training loop: Adam, per-command batches, validation each epoch, early stopping, checkpoints
of the best and the last state, resume, a progress bar and CSV logs.

Nothing finished is lost on an interruption: ``last.pt`` is written after every epoch, every
``checkpoint_every_s`` seconds within an epoch, and on Ctrl-C; ``--resume`` continues from it at the
same batch of the same epoch, with the same batch order and RNG state as an uninterrupted run.
"""

from __future__ import annotations

import json
import math
import signal
import threading
import time
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import torch

from agents import registry
from agents.data.frames import parse_size
from agents.data.offline import OfflineData
from agents.dataclass_cli import as_dict, from_dict
from agents.nn.frame_encoder import FrameEncoder
from agents.train.checkpoint import CheckpointError, model_from_checkpoint, read_checkpoint, save_checkpoint
from agents.train.config import TrainConfig
from agents.train.device import autocast, resolve_device, to_device
from agents.train.csv_log import CsvLog
from agents.train.tasks import TRAINING_TASKS
from vtg_gym.atomic import atomic_open
from vtg_gym.progress import progress_bar

BEST, LAST = "best.pt", "last.pt"
EPOCH_FIELDS = ["epoch", "step", "train_loss", "val_loss", "best_val", "samples_per_s", "epoch_s", "lr"]
STEP_FIELDS = ["step", "epoch", "loss", "samples_per_s", "elapsed_s"]
STEP_LOG_EVERY = 10
#: Options a resumed run may change; every other option comes from the checkpoint.
RESUME_OVERRIDES = ("data", "epochs", "max_steps", "patience", "threads", "checkpoint_every_s", "keep_epochs",
                    "progress", "resume", "device", "amp")


@dataclass
class TrainResult:
    out: Path
    epochs: int
    steps: int
    best_val: float
    best_epoch: int
    stop_reason: str
    history: list[dict[str, Any]] = field(default_factory=list)

    @property
    def best_path(self) -> Path:
        return self.out / BEST

    @property
    def last_path(self) -> Path:
        return self.out / LAST


def _fresh_state(cfg: TrainConfig) -> dict[str, Any]:
    return {"config": as_dict(cfg), "epoch": 0, "batch_in_epoch": 0, "step": 0, "best_val": math.inf,
            "best_epoch": -1, "bad_epochs": 0, "epoch_loss_sum": 0.0, "epoch_samples": 0,
            "history": [], "finished": False, "stop_reason": "", "optimizer": None, "torch_rng": None}


def _epoch_seed(seed: int, epoch: int) -> int:
    return (seed * 1_000_003 + epoch * 7919 + 17) % (2 ** 63)


@contextmanager
def _signals_deferred():
    """Hold SIGINT and SIGTERM until the block ends, then act on them as their handlers would have.
    An interrupt inside ``optimizer.step`` could leave Adam's state half-made (a parameter's first step
    sets ``exp_avg`` before ``exp_avg_sq``), and the checkpoint written on the way out then fails to
    resume (KeyError 'exp_avg_sq').

    The Python-level handlers are swapped for one that only records the signal. Blocking the signals
    with ``pthread_sigmask`` is not enough: it masks the main thread only, the kernel then hands the
    signal to one of torch's threads, and Python still runs the handler in the main thread at its next
    bytecode, inside the step. Off the main thread (where handlers cannot be set) the block runs as is."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    held = [s for s in (signal.SIGINT, signal.SIGTERM) if signal.getsignal(s) is not None]  # None: set outside Python
    old = {s: signal.signal(s, lambda signum, frame: caught.append(signum)) for s in held}
    failed = False
    try:
        yield
    except BaseException:  # the block's own error (a NaN loss, out of memory) goes on as itself: a signal
        failed = True      # held meanwhile is not turned into a KeyboardInterrupt that saves the failed step
        raise
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
        for s in dict.fromkeys([] if failed else caught):  # each signal once, in the order it came
            handler = old[s]
            if callable(handler):
                handler(s, None)
            elif handler == signal.SIG_DFL:
                signal.raise_signal(s)
            # SIG_IGN (SIGINT under nohup ... &): ignored, as it would have been


def evaluate_loss(task: Any, model: torch.nn.Module, data: OfflineData, split: str,
                  device: torch.device = torch.device("cpu"), amp: bool = False) -> float:
    """Sample-weighted mean loss over ``split`` in eval mode (nan if the split has no samples)."""
    model.eval()
    total, n = 0.0, 0
    with torch.no_grad():
        for item in task.plan(data, split, None):
            batch = to_device(task.batch(data, item), device)
            with autocast(device, amp):
                loss = task.loss(model, batch)
            total += float(loss) * len(batch)
            n += len(batch)
    return total / n if n else math.nan


def run_training(cfg: TrainConfig, model_cfg: Any | None = None, log: Callable[[str], None] = print) -> TrainResult:
    """Train ``cfg.model``; ``model_cfg`` (the model's config dataclass) defaults to the registry's."""
    out = Path(cfg.out)
    last_path = out / LAST
    doc = None
    if last_path.exists():
        if not cfg.resume:
            raise FileExistsError(f"{out} already holds a run ({LAST}); pass --resume to continue it "
                                  "or choose another --out")
        doc = read_checkpoint(last_path)
        if doc["model"]["name"] != cfg.model:
            raise CheckpointError(f"{last_path} is a {doc['model']['name']!r} run, not {cfg.model!r}")
        saved = from_dict(TrainConfig, doc["train"]["config"], what=f"{last_path} train config")
        kept = {f.name: getattr(saved, f.name) for f in fields(TrainConfig)
                if f.name not in RESUME_OVERRIDES and f.name != "out" and getattr(cfg, f.name) != getattr(saved, f.name)}
        if kept:
            log("resuming keeps the run's own options, not these given now: "
                + ", ".join(f"{k}={v!r} (given {getattr(cfg, k)!r})" for k, v in kept.items())
                + f"; a resumed run may change only {', '.join(RESUME_OVERRIDES)}")
        cfg = replace(saved, **{k: getattr(cfg, k) for k in RESUME_OVERRIDES})
    elif cfg.resume:
        log(f"no {LAST} in {out}: starting a new run")
    torch.set_flush_denormal(True)  # denormal floats in the LSTM / BN can slow CPU steps by 2-3x
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    spec = registry.get(cfg.model)

    torch.manual_seed(cfg.seed)
    if doc is not None:
        model, model_cfg = model_from_checkpoint(doc, last_path)
        state = {**_fresh_state(cfg), **doc["train"], "config": as_dict(cfg)}
    elif cfg.init_weights:
        size = parse_size(cfg.init_input_size, "--init-input-size") if cfg.init_input_size else None
        model, model_cfg = init_weights(cfg.model, cfg.init_weights, model_cfg, log, input_size=size)
        if cfg.init_trunk:
            init_encoders(model, cfg.init_trunk, log, trunk_only=True)
        state = _fresh_state(cfg)
    else:
        model_cfg = spec.config_cls() if model_cfg is None else model_cfg
        model = spec.make(model_cfg)
        state = _fresh_state(cfg)
        if cfg.pretrained_backbone:
            for trunk in (m for m in model.modules() if hasattr(m, "load_pretrained")):
                trunk.load_pretrained(cfg.pretrained_backbone)
        if cfg.init_encoder:
            init_encoders(model, cfg.init_encoder, log)
        if cfg.zero_init_heads:
            if not hasattr(model, "zero_init_outputs"):
                raise ValueError(f"--zero-init-heads applies to trajectory models, not {cfg.model!r}")
            model.zero_init_outputs()

    data = OfflineData(cfg.data, (model_cfg.input_height, model_cfg.input_width), cfg.split, cfg.seed,
                       frame_splits=("train", "val"), semantic=getattr(model_cfg, "semantic_weight", 0.0) > 0)
    task = TRAINING_TASKS[spec.task](cfg, spec.samples)
    out.mkdir(parents=True, exist_ok=True)
    log(f"{spec.name}: {spec.summary}")
    log(task.describe(data))
    if doc is None and not cfg.init_weights:
        task.fit_normalizers(model, data)  # a fine-tuned model keeps its checkpoint's: its heads were trained on them
    device = resolve_device(cfg.device)
    if cfg.amp and device.type != "cuda":
        raise ValueError(f"--amp is mixed precision on CUDA; this run is on {device} (see --fast-cpu for the CPU)")
    fast_cpu = cfg.use_fast_cpu and device.type == "cpu"
    for enc in (m for m in model.modules() if isinstance(m, FrameEncoder)):
        enc.set_fast_cpu(fast_cpu)
    if device.type == "cpu":  # --fast-cpu auto depends on the CPU, and bfloat16 trunks train to other weights
        log(f"CNN trunks in {'bfloat16 autocast' if fast_cpu else 'float32'} (--fast-cpu {cfg.fast_cpu})")
    if hasattr(task, "prepare"):
        task.prepare(model, data, log)  # on the CPU: the frozen-trunk cache is built once, then kept on disk
    model.to(device)
    if device.type != "cpu":
        log(f"training on {device}{' with bfloat16 autocast' if cfg.amp else ''}")
    optimizer = torch.optim.Adam(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay, fused=True)
    if state["optimizer"] is not None:
        optimizer.load_state_dict(state["optimizer"])
    _write_run_info(out, cfg, spec.name, model_cfg, model, device, fast_cpu)

    epoch_log = CsvLog(out / "log.csv", EPOCH_FIELDS)
    step_log = CsvLog(out / "steps.csv", STEP_FIELDS)
    epoch_log.keep_until("step", state["step"])
    step_log.keep_until("step", state["step"])

    def checkpoint(path: Path, resumable: bool = True) -> None:
        """last.pt carries the optimiser (to resume); best.pt only the model and its bookkeeping."""
        state["torch_rng"] = torch.get_rng_state()
        state["optimizer"] = optimizer.state_dict() if resumable else None
        save_checkpoint(path, spec.name, model_cfg, model, state)

    more_steps = not cfg.max_steps or state["step"] < cfg.max_steps
    if state["finished"] and state["stop_reason"] in ("epochs", "max_steps") and more_steps \
            and state["epoch"] < cfg.epochs:
        state["finished"] = False  # more epochs or steps were asked for
    if state["finished"] or not more_steps or state["epoch"] >= cfg.epochs:
        log(f"run in {out} already finished ({state['stop_reason'] or 'limits reached'}); nothing to do")
        result = _result(out, state)
        _write_result(out, result)  # (again: a run killed after its last checkpoint had not written it)
        return result

    start_time = time.perf_counter()
    last_save = start_time
    # An interrupt (Ctrl-C, SIGTERM) is acted on only between steps and outside an epoch's end: each step
    # (its batch, forward, backward and update) and each epoch's bookkeeping run with the signals held
    # (_signals_deferred), so the state saved on the way out is that of a finished step: the dropout RNG,
    # the batch norms' running statistics and Adam's moments all as they were after it. An interrupt
    # before the first step of this invocation leaves last.pt as it was.
    progressed = False
    try:
        while state["epoch"] < cfg.epochs:
            epoch = state["epoch"]
            plan = task.plan(data, "train", epoch)
            if not plan:
                raise ValueError("no training batches: the training split has fewer than 2 samples per command")
            if state["batch_in_epoch"] == 0:
                torch.manual_seed(_epoch_seed(cfg.seed, epoch))
                state["epoch_loss_sum"], state["epoch_samples"] = 0.0, 0
            else:
                torch.set_rng_state(state["torch_rng"])
            task.train_mode(model) if hasattr(task, "train_mode") else model.train()
            epoch_start = time.perf_counter()
            done_samples = 0
            window_loss, window_n, window_t = 0.0, 0, time.perf_counter()
            bar = progress_bar(len(plan), initial=state["batch_in_epoch"], disable=not cfg.progress,
                               desc=f"{spec.name} epoch {epoch + 1}/{cfg.epochs}", unit="batch", leave=False)
            hit_max = False
            for i in range(state["batch_in_epoch"], len(plan)):
                with _signals_deferred():  # Ctrl-C / SIGTERM land after the step and its bookkeeping
                    batch = to_device(task.batch(data, plan[i]), device)
                    lr = cfg.lr_at(epoch + i / len(plan))
                    for group in optimizer.param_groups:
                        group["lr"] = lr
                    with autocast(device, cfg.amp):
                        loss = task.loss(model, batch)
                    optimizer.zero_grad(set_to_none=True)
                    loss.backward()
                    value = float(loss.detach())
                    if not math.isfinite(value):
                        raise FloatingPointError(f"training loss became {value} at step {state['step'] + 1}")
                    n = len(batch)
                    optimizer.step()
                    state["step"] += 1
                    state["batch_in_epoch"] = i + 1
                    state["epoch_loss_sum"] += value * n
                    state["epoch_samples"] += n
                    progressed = True
                done_samples += n
                window_loss += value * n
                window_n += n
                rate = done_samples / max(time.perf_counter() - epoch_start, 1e-9)
                bar.update(1)
                bar.set_postfix(loss=f"{value:.4f}", samples_s=f"{rate:.1f}")
                if state["step"] % STEP_LOG_EVERY == 0:
                    now = time.perf_counter()
                    step_log.append({"step": state["step"], "epoch": epoch, "loss": window_loss / window_n,
                                     "samples_per_s": window_n / max(now - window_t, 1e-9),
                                     "elapsed_s": now - start_time})
                    window_loss, window_n, window_t = 0.0, 0, now
                if time.perf_counter() - last_save > cfg.checkpoint_every_s:
                    checkpoint(last_path)
                    last_save = time.perf_counter()
                if cfg.max_steps and state["step"] >= cfg.max_steps:
                    hit_max = True
                    break
            bar.close()
            epoch_s = time.perf_counter() - epoch_start
            train_loss = state["epoch_loss_sum"] / max(state["epoch_samples"], 1)
            val_loss = evaluate_loss(task, model, data, "val", device, cfg.amp)  # an interrupt here redoes it
            score = val_loss if math.isfinite(val_loss) else train_loss
            with _signals_deferred():  # the epoch's bookkeeping and its checkpoints, whole or not at all
                partial = state["batch_in_epoch"] < len(plan)  # stopped by --max-steps within the epoch
                progress = epoch + state["batch_in_epoch"] / len(plan)
                if not partial:  # a partial epoch keeps its position, so --resume finishes it
                    state["epoch"] += 1
                    state["batch_in_epoch"] = 0
                improved = score < state["best_val"]
                if improved:
                    state["best_val"], state["best_epoch"], state["bad_epochs"] = score, epoch, 0
                else:
                    state["bad_epochs"] += 1
                row = {"epoch": round(progress, 4), "step": state["step"], "train_loss": train_loss,
                       "val_loss": val_loss, "best_val": state["best_val"],
                       "samples_per_s": done_samples / max(epoch_s, 1e-9), "epoch_s": epoch_s,
                       "lr": optimizer.param_groups[0]["lr"]}
                state["history"].append({k: float(v) for k, v in row.items()})
                epoch_log.append(row)
                log(f"epoch {progress:.4g}: train loss {train_loss:.4f}, val loss {val_loss:.4f}"
                    f"{' (best)' if improved else ''}, {row['samples_per_s']:.1f} samples/s")
                stop = ""
                if hit_max:
                    stop = "max_steps"
                elif state["bad_epochs"] >= cfg.patience:
                    stop = "early_stopping"
                elif state["epoch"] >= cfg.epochs:
                    stop = "epochs"
                state["finished"], state["stop_reason"] = bool(stop), stop
                if improved:
                    checkpoint(out / BEST, resumable=False)
                if cfg.keep_epochs and not partial:
                    checkpoint(out / f"epoch_{state['epoch']}.pt", resumable=False)
                checkpoint(last_path)
                progressed = True
                last_save = time.perf_counter()
            if stop:
                break
    except KeyboardInterrupt:
        if progressed:
            checkpoint(last_path)
            log(f"interrupted: state saved to {last_path}; continue with --resume")
        elif last_path.exists():
            log(f"interrupted before a step: {last_path} left as it was; continue with --resume")
        else:
            log("interrupted before the first step: nothing to save; run the same command again")
        raise
    result = _result(out, state)
    _write_result(out, result)
    log(f"done ({result.stop_reason}): best val loss {result.best_val:.4f} at epoch {result.best_epoch + 1}; "
        f"checkpoints in {out}")
    return result


def init_weights(name: str, path: str, model_cfg: Any | None, log: Callable[[str], None] = print,
                 input_size: tuple[int, int] | None = None) -> tuple[torch.nn.Module, Any]:
    """The model (and its config) of checkpoint ``path``, to fine-tune as a new run of model ``name``;
    model options of the command line (given or default) that differ from the checkpoint's are named in
    the log: the checkpoint's hold, except the input size when ``input_size`` (height, width) [px] is
    given: the same weights then serve a model of that size."""
    doc = read_checkpoint(path)
    if doc["model"]["name"] != name:
        raise ValueError(f"--init-weights {path} is a {doc['model']['name']!r} model, not --model {name!r}")
    model, saved_cfg = model_from_checkpoint(doc, Path(path))  # fp32, a released fp16 file's weights cast up
    if model_cfg is not None:
        resized = ("input_height", "input_width") if input_size is not None else ()
        differ = {f.name: (getattr(saved_cfg, f.name), getattr(model_cfg, f.name)) for f in fields(saved_cfg)
                  if f.name not in resized and getattr(saved_cfg, f.name) != getattr(model_cfg, f.name)}
        if differ:
            log("--init-weights keeps the checkpoint's model options: "
                + ", ".join(f"{k}={a!r} (command line: {b!r})" for k, (a, b) in differ.items()))
    if input_size is not None and input_size != (saved_cfg.input_height, saved_cfg.input_width):
        resized_cfg = replace(saved_cfg, input_height=input_size[0], input_width=input_size[1])
        resized = registry.get(name).make(resized_cfg)
        resized.load_state_dict(model.state_dict())  # no weight depends on the input size
        log(f"input size {saved_cfg.input_height}x{saved_cfg.input_width} -> {input_size[0]}x{input_size[1]} "
            "(--init-input-size)")
        model, saved_cfg = resized, resized_cfg
    log(f"every weight started from {path} ({name}, its normalisations kept)")
    return model, saved_cfg


def init_encoders(model: torch.nn.Module, path: str, log: Callable[[str], None] = print,
                  trunk_only: bool = False) -> None:
    """Start every ``FrameEncoder`` of ``model`` (and its image normalisation) from the frame encoder of
    the model in checkpoint ``path`` (a frame planner, or any model with one encoder); ``trunk_only``:
    its MobileNet-V2 trunk alone, each encoder's projection kept (``--init-trunk``)."""
    flag = "--init-trunk" if trunk_only else "--init-encoder"
    doc = read_checkpoint(path)
    source, _ = model_from_checkpoint(doc, Path(path))
    encoders = [m for m in source.modules() if isinstance(m, FrameEncoder)]
    if len(encoders) != 1:
        raise ValueError(f"{flag} {path}: a {doc['model']['name']!r} model has {len(encoders)} frame "
                         "encoders; expected one (train a frame_planner)")
    state = (encoders[0].trunk if trunk_only else encoders[0]).state_dict()
    targets = [m for m in model.modules() if isinstance(m, FrameEncoder)]
    if not targets:
        raise ValueError(f"{flag}: this model has no frame encoder")
    for enc in targets:
        try:
            (enc.trunk if trunk_only else enc).load_state_dict(state)
        except RuntimeError as e:
            raise ValueError(f"{flag} {path}: its frame encoder does not fit this model's (the "
                             f"MobileNet width and feature size must match): {e}") from e
    model.image_norm.set(source.image_norm.mean, source.image_norm.std)
    log(f"frame {'trunks' if trunk_only else 'encoders'} started from {path} ({doc['model']['name']}, "
        f"{len(targets)} encoders)")


def _result(out: Path, state: dict[str, Any]) -> TrainResult:
    return TrainResult(out, state["epoch"], state["step"], float(state["best_val"]), int(state["best_epoch"]),
                       state["stop_reason"], list(state["history"]))


def _write_result(out: Path, result: TrainResult) -> None:
    """``result.json``: how the run ended."""
    with atomic_open(out / "result.json", "w") as f:
        json.dump({"epochs": result.epochs, "steps": result.steps, "best_val": result.best_val,
                   "best_epoch": result.best_epoch, "stop_reason": result.stop_reason}, f, indent=2)


def _write_run_info(out: Path, cfg: TrainConfig, name: str, model_cfg: Any, model: torch.nn.Module,
                    device: torch.device, fast_cpu: bool) -> None:
    """``run.json``: the configuration as given, and what it resolved to on this machine (``device``,
    ``fast_cpu_used``: whether the trunks ran in bfloat16, which ``--fast-cpu auto`` decides by the CPU)."""
    info = {"train": as_dict(cfg), "model": {"name": name, "config": as_dict(model_cfg)},
            "parameters": sum(p.numel() for p in model.parameters()),
            "resolved": {"device": str(device), "fast_cpu_used": fast_cpu}}
    with atomic_open(out / "run.json", "w") as f:
        f.write(json.dumps(info, indent=2))
