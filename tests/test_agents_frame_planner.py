"""The frame planner (single-frame plan model) and what it is for: starting VTGNet's frame encoders
(--init-encoder), optionally frozen with cached trunk features (--freeze-trunk); and several datasets
training as one."""

import numpy as np
import pytest
import torch

from agents.data.offline import OfflineData
from agents.data.synthetic import SyntheticConfig, write_fixture
from agents.frame_planner import FramePlanner
from agents.train.checkpoint import load_model
from agents.train.config import TrainConfig
from agents.train.loop import run_training
from agents_helpers import H, W, fixture_dataset, scratch_dir, single_thread, tiny_config  # noqa: F401

pytestmark = pytest.mark.usefixtures("single_thread")


def test_outputs_and_command_heads():
    torch.manual_seed(0)
    model = FramePlanner(tiny_config("frame_planner")).eval()
    images = torch.randint(0, 256, (4, 3, H, W), dtype=torch.uint8)
    a = model(images, torch.full((4,), 5.0), torch.tensor([0, 1, 2, 2]))
    assert a.trajectory.shape == (4, 22, 3) and a.lane.shape == (4, 2)
    b = model(images, torch.full((4,), 5.0), torch.tensor([2, 2, 2, 2]))
    assert not torch.allclose(a.trajectory[0], b.trajectory[0]) and torch.equal(a.trajectory[2:], b.trajectory[2:])
    with pytest.raises(ValueError, match="command ids"):
        model(images, torch.full((4,), 5.0), torch.tensor([0, 1, 2, 3]))


def _train(model, out, data, **kw):
    base = dict(model=model, data=data, out=str(out), epochs=3, batch_size=16, lr=3e-3, seed=0,
                progress=False, fast_cpu="off")
    return run_training(TrainConfig(**{**base, **kw}), tiny_config(model), log=lambda *_: None)


def test_frame_planner_learns_and_its_encoder_starts_a_frozen_vtgnet():
    data = fixture_dataset()
    fp_dir = scratch_dir("fp")
    fp = _train("frame_planner", fp_dir, data, epochs=4)
    first, last = fp.history[0]["train_loss"], fp.history[-1]["train_loss"]
    assert last < 0.7 * first, fp.history

    vt_dir = scratch_dir("vt_frozen")
    res = _train("vtgnet", vt_dir, data, epochs=2, batch_size=12, clip_len=6, init_encoder=str(fp_dir / "best.pt"),
                 freeze_trunk=True, zero_init_heads=True)
    assert res.steps > 0
    planner, _ = load_model(fp_dir / "best.pt")
    vtg, _ = load_model(vt_dir / "last.pt")
    src = planner.encoder.trunk.state_dict()
    for branch in vtg.branches:  # every trunk started from the planner's and stayed there
        for k, v in branch.encoder.trunk.state_dict().items():
            assert torch.equal(v, src[k]), k
        assert not torch.equal(branch.encoder.fc.weight, planner.encoder.fc.weight)  # the projections trained
    assert torch.equal(vtg.image_norm.mean, planner.image_norm.mean)

    # the cached-feature path computes what the full model computes on the same windows
    vtg.eval()
    d = OfflineData(data, (H, W), seed=0)
    ep = d.split("train")[0]
    steps = np.arange(30, 42, 2)
    from agents.data.windows import past_steps
    idx = torch.from_numpy(past_steps(steps))
    images = ep.frames[idx]
    motions = torch.from_numpy(ep.windows.motions[steps])
    cmd = torch.from_numpy(ep.command[steps])
    with torch.no_grad():
        pooled = vtg.branches[0].encoder.pooled(vtg.image_norm(ep.frames))
        a = vtg.forward_pooled(pooled, idx, motions, cmd).trajectory
        b = vtg(images, motions, cmd).trajectory
    assert torch.allclose(a, b, atol=1e-4)


def test_frozen_trunk_bn_trains_the_convolutions_and_keeps_the_statistics():
    data = fixture_dataset()
    fp_dir = scratch_dir("fp_bn")
    _train("frame_planner", fp_dir, data, epochs=1)
    vt_dir = scratch_dir("vt_frozen_bn")
    res = _train("vtgnet", vt_dir, data, epochs=1, batch_size=12, clip_len=6, init_encoder=str(fp_dir / "best.pt"),
                 frozen_trunk_bn=True)
    assert res.steps > 0
    planner, _ = load_model(fp_dir / "best.pt")
    vtg, _ = load_model(vt_dir / "last.pt")
    src = planner.encoder.trunk.state_dict()
    for branch in vtg.branches:
        trunk = branch.encoder.trunk.state_dict()
        stats = [k for k in trunk if k.endswith(("running_mean", "running_var"))]
        assert stats and all(torch.equal(trunk[k], src[k]) for k in stats)  # the checkpoint's statistics kept
        convs = [k for k, v in trunk.items() if k.endswith("weight") and v.dim() == 4]
        assert any(not torch.equal(trunk[k], src[k]) for k in convs)  # while the convolutions trained
    # without the option the same run moves the statistics
    moved_dir = scratch_dir("vt_bn_moves")
    assert _train("vtgnet", moved_dir, data, epochs=1, batch_size=12, clip_len=6,
                  init_encoder=str(fp_dir / "best.pt")).steps > 0
    trunk = load_model(moved_dir / "last.pt")[0].branches[0].encoder.trunk.state_dict()
    assert any(not torch.equal(trunk[k], src[k]) for k in trunk if k.endswith("running_var"))


def test_errors_name_the_problem():
    data = fixture_dataset()
    with pytest.raises(ValueError, match="--freeze-trunk needs --init-encoder"):
        TrainConfig(model="vtgnet", data=data, out="x", freeze_trunk=True)
    with pytest.raises(ValueError, match="--frozen-trunk-bn keeps the batch-norm statistics a checkpoint brought"):
        TrainConfig(model="vtgnet", data=data, out="x", frozen_trunk_bn=True)
    with pytest.raises(ValueError, match="--freeze-trunk already fixes the whole trunk"):
        TrainConfig(model="vtgnet", data=data, out="x", init_encoder="fp.pt", freeze_trunk=True, frozen_trunk_bn=True)
    with pytest.raises(ValueError, match="--freeze-trunk applies to the trunks of trajectory models; cilrs"):
        TrainConfig(model="cilrs", data=data, out="x", init_encoder="fp.pt", freeze_trunk=True)
    cilrs_dir = scratch_dir("cilrs_src")
    _train("cilrs", cilrs_dir, data, epochs=1)
    with pytest.raises(ValueError, match="does not fit"):  # another MobileNet width
        run_training(TrainConfig(model="vtgnet", data=data, out=str(scratch_dir("bad")), epochs=1, progress=False,
                                 init_encoder=str(cilrs_dir / "best.pt")),
                     tiny_config("vtgnet", width_mult=0.5), log=lambda *_: None)
    no_plan = write_fixture(SyntheticConfig(out=str(scratch_dir("noplan") / "d"), episodes=3, steps=80, height=H,
                                            width=W))
    from vtg_gym.dataset import load, write_episode
    ds = load(no_plan)
    for i in range(len(ds)):  # strip the plans, as data from an older collector
        ep = ds[i]
        write_episode(no_plan, i, {k: ep[k] for k in ep.keys() if k != "expert_plan"}, ep.attrs)
    with pytest.raises(ValueError, match="expert_plan"):
        _train("frame_planner", scratch_dir("fp_noplan"), no_plan, epochs=1)


def test_several_datasets_train_as_one_and_keep_their_splits():
    a = fixture_dataset(episodes=5, seed=0)
    b = fixture_dataset(episodes=5, seed=3)
    one = OfflineData(a, None, seed=1)
    both = OfflineData([a, b], None, seed=1)
    assert len(both.episodes) == 10
    for split in ("train", "val", "test"):  # the first dataset's episodes keep their split
        assert [i for i in both.splits[split] if i < 5] == one.splits[split]
    assert both.episodes[7].attrs == OfflineData(b, None, seed=1).episodes[2].attrs


def test_init_weights_fine_tunes_a_released_checkpoint_and_keeps_its_normalisations():
    from agents.release import export_release

    data = fixture_dataset()
    src_dir = scratch_dir("ft_src")
    _train("vtgnet", src_dir, data, epochs=1, batch_size=12, clip_len=6)
    released = export_release(src_dir / "best.pt", scratch_dir("ft_rel") / "vtgnet.pt")  # half precision
    source, _ = load_model(released)
    other = fixture_dataset(episodes=5, seed=3)  # other data: other statistics, which must not be refitted
    logs = []
    cfg = TrainConfig(model="vtgnet", data=other, out=str(scratch_dir("ft")), epochs=1, batch_size=12, clip_len=6,
                      lr=1e-6, seed=0, progress=False, fast_cpu="off", init_weights=str(released))
    res = run_training(cfg, tiny_config("vtgnet", lstm_hidden=5), log=logs.append)
    assert any("keeps the checkpoint's model options" in m and "lstm_hidden" in m for m in logs), logs
    tuned, _ = load_model(res.out / "last.pt")
    assert tuned.motion_norm.mean.dtype == torch.float32
    for name in ("image_norm", "motion_norm", "output_scale"):
        for a, b in zip(getattr(tuned, name).buffers(), getattr(source, name).buffers()):
            assert torch.equal(a, b.float()), name
    start = dict(source.named_parameters())
    drift = {k: float((v.detach() - start[k].detach()).abs().max()) for k, v in tuned.named_parameters()}
    assert max(drift.values()) > 0  # it trained
    assert max(drift.values()) < 1e-4  # and a tiny lr moved it little: it started from the checkpoint's weights

    with pytest.raises(ValueError, match="not --model 'cilrs'"):
        run_training(TrainConfig(model="cilrs", data=data, out=str(scratch_dir("ft_bad")), epochs=1, progress=False,
                                 init_weights=str(released)), tiny_config("cilrs"), log=lambda *_: None)
    with pytest.raises(ValueError, match="drop --zero-init-heads"):
        TrainConfig(model="vtgnet", data=data, out="x", init_weights=str(released), zero_init_heads=True)


def test_init_input_size_fine_tunes_the_same_weights_at_another_input_size():
    """--init-input-size: the checkpoint's weights in a model of another input size (the trunk is
    convolutional and globally pooled), which trains and saves that size; bad sizes are named."""
    data = fixture_dataset()
    src_dir = scratch_dir("resize_src")
    _train("vtgnet", src_dir, data, epochs=1, batch_size=12, clip_len=6)
    source, _ = load_model(src_dir / "best.pt")
    size = f"{H + 8}x{W + 16}"
    logs = []
    cfg = TrainConfig(model="vtgnet", data=data, out=str(scratch_dir("resize")), epochs=1, batch_size=12, clip_len=6,
                      lr=1e-6, seed=0, progress=False, fast_cpu="off", init_weights=str(src_dir / "best.pt"),
                      init_input_size=size)
    res = run_training(cfg, tiny_config("vtgnet"), log=logs.append)
    assert any(f"{H}x{W} -> {size}" in m for m in logs), logs
    tuned, doc = load_model(res.out / "last.pt")
    assert (doc["model"]["config"]["input_height"], doc["model"]["config"]["input_width"]) == (H + 8, W + 16)
    start = dict(source.named_parameters())
    drift = max(float((v.detach() - start[k].detach()).abs().max()) for k, v in tuned.named_parameters())
    assert 0 < drift < 1e-4  # trained, from the checkpoint's weights
    with pytest.raises(ValueError, match="--init-input-size is HxW in pixels"):
        TrainConfig(model="vtgnet", data=data, out="x", init_weights="a.pt", init_input_size="88by200")
    with pytest.raises(ValueError, match="give --init-weights"):
        TrainConfig(model="vtgnet", data=data, out="x", init_input_size="88x200")


def test_init_trunk_swaps_the_trunks_of_a_fine_tune_and_keeps_its_projections():
    """--init-weights VTGNET --init-trunk FP: every branch's trunk (and the image normalisation) from
    the frame planner, every other weight from the VTGNet checkpoint; frozen, the trunks stay so."""
    data = fixture_dataset()
    fp_dir, vt_dir = scratch_dir("trunk_fp"), scratch_dir("trunk_vt")
    _train("frame_planner", fp_dir, data, epochs=1)
    _train("vtgnet", vt_dir, data, epochs=1, batch_size=12, clip_len=6, seed=1)
    planner, _ = load_model(fp_dir / "best.pt")
    source, _ = load_model(vt_dir / "best.pt")
    cfg = TrainConfig(model="vtgnet", data=data, out=str(scratch_dir("trunk_ft")), epochs=1, batch_size=12, clip_len=6,
                      lr=1e-6, seed=0, progress=False, fast_cpu="off", init_weights=str(vt_dir / "best.pt"),
                      init_trunk=str(fp_dir / "best.pt"), freeze_trunk=True)
    logs = []
    res = run_training(cfg, tiny_config("vtgnet"), log=logs.append)
    assert any("frame trunks started from" in m for m in logs), logs
    tuned, _ = load_model(res.out / "last.pt")
    src = planner.encoder.trunk.state_dict()
    for branch, before in zip(tuned.branches, source.branches):
        for k, v in branch.encoder.trunk.state_dict().items():
            assert torch.equal(v, src[k]), k
        assert (branch.encoder.fc.weight - before.encoder.fc.weight).abs().max() < 1e-4  # its own projection
        assert not torch.equal(branch.encoder.fc.weight, planner.encoder.fc.weight)
    assert torch.equal(tuned.image_norm.mean, planner.image_norm.mean)
    with pytest.raises(ValueError, match="give --init-weights"):
        TrainConfig(model="vtgnet", data=data, out="x", init_trunk=str(fp_dir / "best.pt"))
