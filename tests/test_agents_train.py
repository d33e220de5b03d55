import csv
import json
import re
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pytest
import torch

from agents import registry
from agents.data.offline import OfflineData
from agents.dataclass_cli import field_docs, parse
from agents.train.__main__ import main as train_main
from agents.train.__main__ import make_parser
from agents.train.checkpoint import read_checkpoint
from agents.train.config import TrainConfig
from agents.train.loop import run_training
from agents.train.tasks import TrajectoryTask
from agents.trajectory.losses import squared_error_loss
from agents_helpers import H, W, fixture_dataset, scratch_dir, single_thread, tiny_config  # noqa: F401
from vtg_gym.routing.route_parts import PARTS

pytestmark = pytest.mark.usefixtures("single_thread")


@dataclass
class _Demo:
    """A demo config."""

    name: str
    """Who."""
    mode: Literal["a", "b"] = "a"
    """Which mode."""
    sizes: tuple[int, ...] = (1, 2)
    """Some sizes [px]."""
    flag: bool = True
    """A switch."""
    pick: str = field(default="x", metadata={"choices": lambda: ["x", "y"]})
    """Dynamic choices."""


def test_dataclass_cli_parses_types_and_documents_fields(capsys):
    cfg = parse(_Demo, ["--name", "n", "--mode", "b", "--sizes", "3", "4", "5", "--no-flag", "--pick", "y"])
    assert cfg == _Demo("n", "b", (3, 4, 5), False, "y")
    assert field_docs(_Demo)["sizes"] == "Some sizes [px]."
    with pytest.raises(SystemExit):
        parse(_Demo, ["--name", "n", "--mode", "c"])
    err = capsys.readouterr().err
    assert "invalid choice: 'c'" in err and "'a', 'b'" in err
    with pytest.raises(SystemExit):
        parse(_Demo, ["--name", "n", "--colour", "red"])
    assert "unrecognized arguments: --colour" in capsys.readouterr().err


def test_train_help_lists_docs_and_model_options(capsys):
    help_text = make_parser("vtgnet").format_help()
    assert "Adam learning rate (the paper: 1e-4)." in help_text
    assert "--width-mult" in help_text and "MobileNet-V2 width multiplier" in help_text
    assert "--attention-widths" in help_text
    assert "--speed-dim" in make_parser("cilrs").format_help()
    assert "--width-mult" not in make_parser(None).format_help()
    for name in registry.names():
        assert name in make_parser(None).format_help()


@pytest.mark.parametrize("argv,message", [
    (["--model", "vtgnett"], "invalid choice: 'vtgnett'"),
    (["--batch-size", "1"], "--batch-size must be >= 2"),
    (["--lr", "fast"], "argument --lr: invalid float value: 'fast'"),
    (["--image-stats", "coco"], "invalid choice: 'coco'"),
    (["--width-mult", "-1"], "width_mult must be > 0"),
    (["--width-mult", "nan"], "width_mult must be a finite number"),
    (["--weight-decay", "-0.1"], "--weight-decay must be >= 0"),
    (["--lr", "nan"], "--lr must be a finite number"),  # NaN passes a plain `<= 0` check
    (["--lr", "inf"], "--lr must be a finite number"),
    (["--split", "nan", "1", "1"], "--split must be a finite number"),
    (["--checkpoint-every-s", "nan"], "--checkpoint-every-s must be a finite number"),
])
def test_bad_values_give_clear_errors(argv, message, capsys):
    base = {"--model": "vtgnet", "--data": "d", "--out": "o"}
    args = []
    for k, v in base.items():
        if k not in argv:
            args += [k, v]
    with pytest.raises(SystemExit) as e:
        train_main(args + argv)
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert message in err
    if "vtgnett" in message:
        assert "vtgnet" in err and "cilrs_pp" in err  # names the valid choices


def test_unknown_model_names_valid_ones():
    with pytest.raises(ValueError, match="valid models: vtgnet, cnn_fc"):
        TrainConfig(model="nope", data="d", out="o")
    with pytest.raises(KeyError, match="valid models"):
        registry.get("nope")


def _cfg(out, **kw):
    base = dict(model="vtgnet", data=fixture_dataset(), out=str(out), epochs=2, batch_size=8, clip_len=4,
                progress=False, seed=0)
    return TrainConfig(**{**base, **kw})


def _rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


@pytest.mark.slow
def test_training_writes_checkpoints_logs_and_resumes_exactly():
    out_a, out_b = scratch_dir("run_a"), scratch_dir("run_b")
    quiet = lambda *_: None  # noqa: E731
    full = run_training(_cfg(out_a, keep_epochs=True), tiny_config("vtgnet"), log=quiet)
    assert full.stop_reason == "epochs" and full.epochs == 2
    for f in ("best.pt", "last.pt", "log.csv", "steps.csv", "run.json", "result.json"):
        assert (out_a / f).exists(), f
    # --keep-epochs: each finished epoch's model, the last one equal to last.pt's
    epochs = [read_checkpoint(out_a / f"epoch_{k}.pt")["state_dict"] for k in (1, 2)]
    last_sd = read_checkpoint(out_a / "last.pt")["state_dict"]
    assert all(torch.equal(v, epochs[1][k]) for k, v in last_sd.items())
    assert not all(torch.equal(v, epochs[0][k]) for k, v in last_sd.items())
    assert sorted(p.name for p in out_a.glob("epoch_*.pt")) == ["epoch_1.pt", "epoch_2.pt"]
    assert len(_rows(out_a / "log.csv")) == 2
    info = json.loads((out_a / "run.json").read_text())
    assert info["model"]["name"] == "vtgnet" and info["parameters"] > 0
    # what --fast-cpu auto resolved to on this CPU is recorded: bfloat16 trunks train to other weights
    from agents.train.config import native_bf16
    assert info["resolved"] == {"device": "cpu", "fast_cpu_used": native_bf16()}

    # Interrupted mid-epoch (--max-steps), then resumed: the same weights as the uninterrupted run.
    stop_at = full.steps // 2 - 1
    part = run_training(_cfg(out_b, max_steps=stop_at), tiny_config("vtgnet"), log=quiet)
    assert part.steps == stop_at and part.stop_reason == "max_steps"
    with pytest.raises(FileExistsError, match="--resume"):
        run_training(_cfg(out_b), tiny_config("vtgnet"), log=quiet)
    said = []
    resumed = run_training(_cfg(out_b, resume=True, lr=0.5, keep_epochs=True), log=said.append)
    assert resumed.steps == full.steps and resumed.epochs == 2
    # the learning rate is the run's own (and the user is told); --keep-epochs may be added on resume
    assert any("keeps the run's own options" in m and "lr=" in m and "given 0.5" in m for m in said), said
    assert (out_b / "epoch_2.pt").is_file()
    a, b = read_checkpoint(out_a / "last.pt"), read_checkpoint(out_b / "last.pt")
    for k, v in a["state_dict"].items():
        assert torch.equal(v, b["state_dict"][k]), k
    steps = [int(r["step"]) for r in _rows(out_b / "steps.csv")]
    assert steps == sorted(set(steps))  # nothing logged twice
    again = run_training(_cfg(out_b, resume=True), log=quiet)
    assert again.steps == full.steps  # finished: nothing more to do
    (out_b / "result.json").unlink()  # as if killed between the last checkpoint and result.json
    run_training(_cfg(out_b, resume=True), log=quiet)
    assert json.loads((out_b / "result.json").read_text())["steps"] == full.steps
    # The best checkpoint rebuilds the model with the training statistics.
    best = read_checkpoint(out_a / "best.pt")
    assert best["model"]["config"]["input_height"] == H and best["train"]["optimizer"] is None
    assert bool(best["state_dict"]["image_norm.fitted"]) and bool(best["state_dict"]["output_scale.fitted"])


def test_ctrl_c_inside_a_training_step_resumes_to_the_uninterrupted_weights(monkeypatch):
    """Ctrl-C lands mid-step, after the forward pass has drawn its dropout and moved the batch norms'
    statistics: it is acted on once the step is done, so the state saved is a finished step's and
    --resume ends with the same weights and buffers as a run never interrupted."""
    import signal

    from agents.train.tasks import TRAINING_TASKS

    quiet = lambda *_: None  # noqa: E731
    model_cfg = tiny_config("cnn_fc", feature_dropout=0.3)
    out_a, out_b = scratch_dir("ctrl_c_a"), scratch_dir("ctrl_c_b")
    full = run_training(_cfg(out_a, model="cnn_fc", epochs=1), model_cfg, log=quiet)
    assert full.steps > 6
    task_cls = TRAINING_TASKS["trajectory"]
    original = task_cls.loss
    calls = []

    def loss(self, model, batch):
        value = original(self, model, batch)
        if model.training:
            calls.append(1)
            if len(calls) == 5:
                signal.raise_signal(signal.SIGINT)  # the forward pass is done, the update not yet
        return value

    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        monkeypatch.setattr(task_cls, "loss", loss)
        with pytest.raises(KeyboardInterrupt):
            run_training(_cfg(out_b, model="cnn_fc", epochs=1), model_cfg, log=quiet)
    finally:
        signal.signal(signal.SIGINT, old)
        monkeypatch.setattr(task_cls, "loss", original)
    assert read_checkpoint(out_b / "last.pt")["train"]["step"] == 5  # the step it was in, finished
    # A second Ctrl-C, early in the resume (before its first step): last.pt stays as it was.
    saved = (out_b / "last.pt").read_bytes()

    def plan(self, *args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(task_cls, "plan", plan)
    with pytest.raises(KeyboardInterrupt):
        run_training(_cfg(out_b, model="cnn_fc", epochs=1, resume=True), log=quiet)
    monkeypatch.undo()
    assert (out_b / "last.pt").read_bytes() == saved
    run_training(_cfg(out_b, model="cnn_fc", epochs=1, resume=True), log=quiet)
    a, b = read_checkpoint(out_a / "last.pt")["state_dict"], read_checkpoint(out_b / "last.pt")["state_dict"]
    for k, v in a.items():
        assert torch.equal(v, b[k]), k


def test_a_step_that_fails_while_a_signal_is_held_fails_as_itself():
    """Ctrl-C during a step that then fails (a NaN loss): the failure is raised, not a KeyboardInterrupt
    whose handler would save the failed step as resumable; the handlers are put back."""
    import signal

    from agents.train.loop import _signals_deferred

    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(FloatingPointError):
            with _signals_deferred():
                signal.raise_signal(signal.SIGINT)
                raise FloatingPointError("training loss became nan")
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        with pytest.raises(KeyboardInterrupt):  # a block that ends well acts on the held signal after it
            with _signals_deferred():
                signal.raise_signal(signal.SIGINT)
    finally:
        signal.signal(signal.SIGINT, old)


def test_zero_init_heads_is_for_trajectory_models_only():
    with pytest.raises(ValueError, match="--zero-init-heads applies to trajectory models"):
        run_training(_cfg(scratch_dir("zi"), model="cilrs", zero_init_heads=True), tiny_config("cilrs"),
                     log=lambda *_: None)


def test_cli_entry_point_trains(capsys):
    out = scratch_dir("cli")
    code = train_main(["--model", "cnn_fc", "--data", fixture_dataset(), "--out", str(out), "--epochs", "1",
                       "--batch-size", "8", "--no-progress", "--input-height", str(H), "--input-width", str(W),
                       "--width-mult", "0.25", "--fc-widths", "32", "16"])
    assert code == 0
    text = capsys.readouterr().out
    assert "command turn_left" in text and "epoch 1: train loss" in text
    assert read_checkpoint(out / "best.pt")["model"]["config"]["fc_widths"] == [32, 16]


def _tiny_training(name: str, steps: int):
    """Train ``name`` on one short noise-free episode (batches of 2 clips of 6): errors before/after."""
    torch.manual_seed(0)
    path = fixture_dataset(episodes=1, steps=110, noise=False, seed=7)
    data = OfflineData(path, (H, W), ratios=(1, 0, 0), seed=0)
    cfg = TrainConfig(model=name, data=path, out="unused", batch_size=12, clip_len=6, lr=3e-3, seed=0, labels="future")
    task = TrajectoryTask(cfg, "trajectory")
    model = registry.get(name).make(tiny_config(name))
    task.fit_normalizers(model, data)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    batches = [task.batch(data, item) for item in task.plan(data, "train", 0)]
    model.train()

    def measure() -> tuple[float, float]:
        with torch.no_grad():
            losses = [float(task.loss(model, b)) for b in batches]
            errors = [float(squared_error_loss(task.forward(model, b).trajectory, b.target)) for b in batches]
        return float(np.mean(losses)), float(np.mean(errors))

    before = measure()
    for step in range(steps):
        loss = task.loss(model, batches[step % len(batches)])
        opt.zero_grad()
        loss.backward()
        opt.step()
    return before, measure()


@pytest.mark.slow
def test_a_model_overfits_a_tiny_fixture():
    """M1 (VTGNet without the uncertainty head: its loss is the squared error) in 500 steps: the
    training loss falls at least 10x. At a constant 3e-3 the loss wanders on its way down, and where it
    stands after a given step depends on the CPU's float rounding: after 300 steps it was 14x on one
    AVX2 CPU and 7.5x on an AVX-512 one (one thread); on that CPU, every 50 steps: 1.9, 3.3, 4.6, 6.0,
    6.5, 7.5, 15.7, 19.9, 24.0, 28.9x. An untrained or broken model stays near 1x."""
    (loss0, _), (loss1, _) = _tiny_training("m1", 500)
    assert loss1 < loss0 / 10, (loss0, loss1)


@pytest.mark.slow
def test_vtgnet_learns_a_tiny_fixture():
    """The heteroscedastic loss can go below zero (it is a negative log-likelihood), so "10x lower"
    is not defined for it; in 300 steps VTGNet must lower it by a nat per output and cut its
    trajectory error by more than a quarter (it also learns where to be uncertain, so the error alone
    falls less than M1's: measured 0.19 -> 0.10 on one AVX2 CPU; the bound leaves room for another
    CPU's float rounding over 300 steps, and an untrained or broken model stays near 1x)."""
    (loss0, err0), (loss1, err1) = _tiny_training("vtgnet", 300)
    assert loss1 < loss0 - 1.0, (loss0, loss1)
    assert err1 < 0.75 * err0, (err0, err1)


def test_fast_cpu_auto_follows_native_bf16(monkeypatch):
    from agents.train import config as train_config
    from agents.train.config import TrainConfig

    base = dict(model="vtgnet", data=("d",), out="o")
    for native in (True, False):
        monkeypatch.setattr(train_config, "native_bf16", lambda native=native: native)
        assert TrainConfig(**base).use_fast_cpu is native  # auto: on only where bf16 is native
        assert TrainConfig(**base, fast_cpu="on").use_fast_cpu and not TrainConfig(**base, fast_cpu="off").use_fast_cpu
    assert TrainConfig(**base, fast_cpu=True).fast_cpu == "on"  # old run.json / checkpoint values
    with pytest.raises(ValueError, match="auto, on or off"):
        TrainConfig(**base, fast_cpu="fast")


def test_sigterm_mid_epoch_keeps_the_progress_and_resume_goes_on_from_it():
    """A background training run (SIGINT ignored there) stopped by SIGTERM saves last.pt where it was,
    exits 130, and --resume continues from that step, not from 0 (time-based checkpoints on the way)."""
    import signal
    import subprocess
    import sys
    import time

    out = scratch_dir("sigterm")
    args = [sys.executable, "-m", "agents.train", "--model", "cnn_fc", "--data", fixture_dataset(), "--out", str(out),
            "--batch-size", "4", "--no-progress", "--input-height", str(H), "--input-width", str(W),
            "--width-mult", "0.25", "--fc-widths", "16", "8", "--threads", "1", "--checkpoint-every-s", "0.2"]
    proc = subprocess.Popen(args + ["--epochs", "50"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))  # as under nohup ... &
    deadline = time.monotonic() + 300
    while not (out / "last.pt").exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)  # the first time-based checkpoint, written mid-epoch
    assert proc.poll() is None, proc.stdout.read()
    proc.send_signal(signal.SIGTERM)
    text, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130, text
    assert "interrupted: state saved" in text
    done = read_checkpoint(out / "last.pt")["train"]["step"]
    assert done > 0
    resumed = subprocess.run(args + ["--epochs", "50", "--max-steps", str(done + 3), "--resume"], capture_output=True,
                             text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stdout + resumed.stderr
    assert read_checkpoint(out / "last.pt")["train"]["step"] == done + 3
    steps = [int(r["step"]) for r in _rows(out / "steps.csv")]
    assert steps == sorted(set(steps))


def test_a_signal_delivered_to_another_thread_during_the_step_is_acted_on_after_it():
    """SIGTERM sent while the step runs, and taken by another thread (as the kernel does when the main
    thread masks it, with torch's threads about): its handler runs after the block, not inside it."""
    import os
    import signal
    import threading

    from agents.train.loop import _signals_deferred

    seen: list[str] = []
    go, sent = threading.Event(), threading.Event()

    def send() -> None:  # started before the block, so this thread does not mask the signal
        go.wait(10)
        os.kill(os.getpid(), signal.SIGTERM)
        sent.set()

    def handler(signum, frame) -> None:
        seen.append("handler")

    old = signal.signal(signal.SIGTERM, handler)
    sender = threading.Thread(target=send)
    sender.start()
    try:
        with _signals_deferred():
            go.set()
            assert sent.wait(10)
            for _ in range(100_000):  # bytecodes, where a pending Python handler would run
                pass
            seen.append("block done")
        assert seen == ["block done", "handler"]
        assert signal.getsignal(signal.SIGTERM) is handler  # put back as it was
    finally:
        go.set()
        sender.join()
        signal.signal(signal.SIGTERM, old)


def test_route_part_of_each_sample_follows_its_episodes_commands():
    """A left turn of 10 steps, then straight: the 45 steps (3 s at 15 Hz) after it are its exit, the
    rest straight, per episode."""
    from types import SimpleNamespace

    from agents.evaluate import route_part

    command = np.array([2] * 5 + [0] * 10 + [2] * 60)
    time_s = np.arange(75) / 15.0
    data = SimpleNamespace(episodes=[SimpleNamespace(command=np.full(75, 2), time_s=time_s),
                                     SimpleNamespace(command=command, time_s=time_s)])
    parts = route_part(data, np.array([1, 1, 1, 1, 1, 0]), np.array([0, 5, 15, 59, 60, 10]))
    assert parts.tolist() == ["straight", "left", "after turn", "after turn", "straight", "straight"]


def test_evaluate_cli_writes_metrics_that_match_its_predictions(capsys):
    from agents.evaluate import Predictions, main as evaluate_main

    out = scratch_dir("eval_run")
    run_training(_cfg(out, epochs=1), tiny_config("vtgnet"), log=lambda *_: None)
    ev = out / "eval"
    assert evaluate_main(["--checkpoint", str(out / "best.pt"), "--data", fixture_dataset(), "--out", str(ev)]) == 0
    assert "vtgnet on test" in capsys.readouterr().out
    pred = Predictions.load(ev / "predictions.npz")
    assert pred.trajectory.shape == pred.target.shape and pred.trajectory.shape[1:] == (22, 3)
    ade = np.linalg.norm(pred.trajectory[..., :2] - pred.target[..., :2], axis=2).mean()
    lines = (ev / "metrics.csv").read_text().splitlines()
    header, overall = lines[0].split(","), lines[1].split(",")
    assert overall[0] == "all" and float(overall[header.index("e_ad")]) == pytest.approx(ade, rel=1e-5)
    assert int(overall[-1]) == len(pred.target)
    # The constant-velocity reference on the same samples, and the model's E_ad as a share of it.
    v0 = pred.motions[:, -1, 2]
    t = pred.point_dt * np.arange(1, 23)
    ref_ade = np.hypot(pred.target[..., 0], pred.target[..., 1] - v0[:, None] * t).mean()
    share = re.search(r"E_ad of the model / E_ad of the reference: (\d+\.\d\d)", (ev / "metrics.md").read_text())
    assert share and float(share.group(1)) == pytest.approx(ade / ref_ade, abs=0.006)
    # Per part of the route: every sample in one part, the turn parts exactly the turn commands.
    part_rows = [r.split(",") for r in lines if r.split(",")[0] in PARTS]
    assert sum(int(r[-1]) for r in part_rows) == len(pred.target)
    assert np.array_equal(pred.part == "left", pred.command == 0)
    assert np.array_equal(pred.part == "right", pred.command == 1)
    assert "### part" in (ev / "metrics.md").read_text()
    # --split all: every episode (a held-out dataset the model never trained on), more samples than test.
    assert evaluate_main(["--checkpoint", str(out / "best.pt"), "--data", fixture_dataset(), "--out", str(ev / "all"),
                          "--split", "all"]) == 0
    assert "vtgnet on all" in capsys.readouterr().out
    assert len(Predictions.load(ev / "all" / "predictions.npz").target) > len(pred.target)
    with pytest.raises(SystemExit):
        evaluate_main(["--checkpoint", str(out / "best.pt"), "--data", fixture_dataset(), "--out", str(ev),
                       "--split", "everything"])
    err = capsys.readouterr().err
    assert "'everything'" in err and "'all'" in err  # the bad value and the valid choices
    # Errors: a control model has no open-loop trajectory metrics; a missing checkpoint is named.
    cil = scratch_dir("eval_cilrs")
    run_training(_cfg(cil, model="cilrs", epochs=1), tiny_config("cilrs"), log=lambda *_: None)
    assert evaluate_main(["--checkpoint", str(cil / "best.pt"), "--data", fixture_dataset(), "--out", str(ev)]) == 2
    assert "not a trajectory model" in capsys.readouterr().err
    assert evaluate_main(["--checkpoint", str(cil / "nope.pt"), "--data", fixture_dataset(), "--out", str(ev)]) == 2


def test_cosine_learning_rate_falls_from_lr_to_its_floor_over_the_epochs():
    cfg = _cfg("x", lr=1e-3, lr_schedule="cosine", lr_min_ratio=0.1, epochs=4)
    assert cfg.lr_at(0.0) == pytest.approx(1e-3) and cfg.lr_at(4.0) == pytest.approx(1e-4)
    assert cfg.lr_at(2.0) == pytest.approx(0.55e-3)  # half-way: the mean of the two
    assert all(cfg.lr_at(a) > cfg.lr_at(a + 0.5) for a in (0.0, 1.0, 2.5))
    assert _cfg("x", lr=1e-3).lr_at(3.0) == 1e-3  # constant: the paper's
    with pytest.raises(ValueError, match="--lr-schedule must be constant or cosine"):
        _cfg("x", lr_schedule="step")
    out = scratch_dir("cosine")
    run_training(_cfg(out, lr=1e-3, lr_schedule="cosine", lr_min_ratio=0.1), tiny_config("vtgnet"), log=lambda *_: None)
    lrs = [float(r["lr"]) for r in _rows(out / "log.csv")]  # the rate of each epoch's last step
    assert 1e-4 < lrs[1] < lrs[0] < 1e-3 and lrs[1] < 2e-4


def test_device_options_resolve_here_and_fail_clearly():
    from agents.train.device import resolve_device

    assert resolve_device("cpu").type == "cpu"
    assert resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    with pytest.raises(ValueError, match=r"valid choices are \['auto', 'cpu', 'cuda'\]"):
        TrainConfig(model="vtgnet", data="d", out="o", device="tpu")
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="sees no CUDA GPU"):
            resolve_device("cuda")
        with pytest.raises(ValueError, match="--amp is mixed precision on CUDA"):
            run_training(_cfg(scratch_dir("amp_cpu"), amp=True, epochs=1), tiny_config("vtgnet"), log=lambda *_: None)
    # --device auto on this machine trains exactly as the default
    a = run_training(_cfg(scratch_dir("dev_default"), epochs=1), tiny_config("vtgnet"), log=lambda *_: None)
    b = run_training(_cfg(scratch_dir("dev_auto"), epochs=1, device="auto"), tiny_config("vtgnet"), log=lambda *_: None)
    if not torch.cuda.is_available():
        sa, sb = (read_checkpoint(r.out / "last.pt")["state_dict"] for r in (a, b))
        assert all(torch.equal(v, sb[k]) for k, v in sa.items())


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA GPU")
@pytest.mark.parametrize("model", ["vtgnet", "cilrs", "frame_planner"])
def test_the_loss_on_cuda_matches_the_cpu(model):
    from agents.train.device import to_device
    from agents.train.tasks import TRAINING_TASKS

    cfg = TrainConfig(model=model, data=fixture_dataset(), out="o", batch_size=8, clip_len=4, progress=False,
                      fast_cpu="off", history_dropout=0.0)
    spec = registry.get(model)
    torch.manual_seed(0)
    net = spec.make(tiny_config(model))
    data = OfflineData(cfg.data, (H, W), cfg.split, cfg.seed, frame_splits=("train", "val"))
    task = TRAINING_TASKS[spec.task](cfg, spec.samples)
    task.fit_normalizers(net, data)
    net.eval()
    batch = task.batch(data, task.plan(data, "train", 0)[0])
    with torch.no_grad():
        on_cpu = float(task.loss(net, batch))
        on_gpu = float(task.loss(net.to("cuda"), to_device(batch, torch.device("cuda"))))
    assert on_gpu == pytest.approx(on_cpu, rel=1e-3, abs=1e-4)


@pytest.mark.parametrize("model", ["vtgnet", "cilrs_pp"])
def test_turn_oversample_draws_each_turn_sample_that_many_times_an_epoch(model):
    """Samples under a turn command or within 3 s after one (vtg_gym.routing.route_parts) are drawn
    turn_oversample times an epoch, every other sample once, by trajectory and single-frame models
    alike; evaluation draws each sample once; --stop-oversample is refused for a control model."""
    from collections import Counter

    from agents.train.tasks import TRAINING_TASKS

    cfg = TrainConfig(model=model, data=fixture_dataset(), out="o", batch_size=8, clip_len=4, progress=False,
                      turn_oversample=3)
    data = OfflineData(cfg.data, (H, W), cfg.split, cfg.seed, frame_splits=())
    spec = registry.get(model)
    task = TRAINING_TASKS[spec.task](cfg, spec.samples)
    for other in data.episodes:
        other.command = np.full(len(other.command), 2)  # every episode straight on, but for
    ep = data.split("train")[0]
    ep.command[40:60] = 0  # a left turn from step 40 to 59, then 3 s (45 steps) of its exit
    turns = {(ep.index, t) for t in range(40, 105) if task.mask(ep)[t]}
    assert len(turns) > 30 and "turns+exits (drawn 3x)" in task.describe(data)

    def drawn(plan):
        if spec.task == "trajectory":
            return Counter((c.episode, int(s)) for batch in plan for c in batch for s in c.steps)
        return Counter((int(e), int(t)) for batch in plan for e, t in batch)

    counts = drawn(task.plan(data, "train", 0))
    others = [n for k, n in counts.items() if k not in turns]
    assert max(others) == 1 and max(counts[k] for k in turns) == 3
    assert sum(counts[k] for k in turns) >= 3 * len(turns) - 4  # a last batch under 2 samples is dropped
    assert (ep.index, 105) not in turns and counts.get((ep.index, 105), 1) == 1
    assert max(drawn(task.plan(data, "val", None)).values()) == 1
    with pytest.raises(ValueError, match="--turn-oversample must be >= 1"):
        TrainConfig(model=model, data="d", out="o", turn_oversample=0)
    if spec.task != "trajectory":
        with pytest.raises(ValueError, match="--stop-oversample draws trajectory labels' stops"):
            TrainConfig(model=model, data="d", out="o", stop_oversample=2)


def test_stop_oversample_draws_each_stop_sample_that_many_times_an_epoch():
    from collections import Counter

    cfg = TrainConfig(model="vtgnet", data=fixture_dataset(), out="o", batch_size=8, clip_len=4, progress=False,
                      stop_oversample=3)
    data = OfflineData(cfg.data, (H, W), cfg.split, cfg.seed, frame_splits=())
    task = TrajectoryTask(cfg, "trajectory")
    ep = data.split("train")[0]
    ep.plan = np.array(ep.plan)
    ep.plan[40:70, -1, 2] = 0.5  # the expert's plan comes to rest 3 s ahead at these steps
    stops = {(ep.index, int(t)) for t in np.flatnonzero(task.stops(ep))}
    assert 0 < len(stops) <= 30 and all(ep.windows.motions[t, -1, 2] > 3.0 for _, t in stops)
    assert "stops (drawn 3x)" in task.describe(data)

    def drawn(plan):
        return Counter((c.episode, int(s)) for batch in plan for c in batch for s in c.steps)

    counts = drawn(task.plan(data, "train", 0))
    others = [n for k, n in counts.items() if k not in stops]
    assert max(others) == 1 and max(counts[k] for k in stops) == 3
    assert sum(counts[k] for k in stops) >= 3 * len(stops) - 4  # a command's last batch under 2 samples is dropped
    assert max(drawn(task.plan(data, "val", None)).values()) == 1  # evaluation: each sample once
    plain = TrajectoryTask(TrainConfig(model="vtgnet", data=cfg.data, out="o", batch_size=8, clip_len=4), "trajectory")
    assert max(drawn(plain.plan(data, "train", 0)).values()) == 1
    with pytest.raises(ValueError, match="--stop-oversample must be >= 1"):
        TrainConfig(model="vtgnet", data="d", out="o", stop_oversample=0)
