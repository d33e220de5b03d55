"""The fused inference copy of VTGNet plans what the model plans (agents.driving.fused_vtgnet)."""

import numpy as np
import pytest
import torch
from torch import nn

from agents.driving import TrajectoryPlanner
from agents.driving.fused_vtgnet import FusedVTGNet, can_fuse
from agents.nn.fold import compose_linears, fold_conv_bn, fold_linear_bn
from agents.vtgnet import M1, VTGNet
from agents_helpers import H, W, single_thread, tiny_vtgnet_config  # noqa: F401

pytestmark = pytest.mark.usefixtures("single_thread")


def trained_looking_vtgnet(**kw) -> VTGNet:
    """A tiny VTGNet whose batch norms, standardisers and output scale are far from identity, as a
    trained model's are (a fresh one would hide a fold that drops a running mean or a scale)."""
    torch.manual_seed(0)
    model = VTGNet(tiny_vtgnet_config(attention_gain=12.0, **kw))
    g = torch.Generator().manual_seed(1)
    for m in model.modules():
        if isinstance(m, nn.modules.batchnorm._BatchNorm):
            m.running_mean.copy_(0.3 * torch.randn(m.num_features, generator=g))
            m.running_var.copy_(0.5 + torch.rand(m.num_features, generator=g))
            m.weight.data.copy_(1 + 0.2 * torch.randn(m.num_features, generator=g))
            m.bias.data.copy_(0.1 * torch.randn(m.num_features, generator=g))
    model.motion_norm.set(torch.tensor([0.1, -6.0, 7.0]), torch.tensor([0.5, 4.0, 2.5]))
    model.output_scale.set(torch.randn(66, generator=g), 2.0 + 3.0 * torch.rand(66, generator=g))
    model.image_norm.set(torch.tensor([0.45, 0.46, 0.4]), torch.tensor([0.22, 0.23, 0.21]))
    return model.eval()


def test_fused_encode_and_decode_equal_the_model():
    model = trained_looking_vtgnet()
    fused = FusedVTGNet(model)
    g = torch.Generator().manual_seed(2)
    frames = torch.randint(0, 256, (12, 3, H, W), dtype=torch.uint8, generator=g)
    motions = torch.tensor([0.0, -6.0, 7.0]) + torch.randn(2, 12, 3, generator=g) * torch.tensor([0.5, 4.0, 2.0])
    with torch.no_grad():
        for branch in range(3):
            feats = model.encode(branch, frames)
            fused_feats = fused.encode(branch, frames)
            d = feats.shape[1]
            assert fused_feats.shape == (12, d + 4 * model.config.lstm_hidden)
            assert torch.allclose(fused_feats[:, :d], feats, atol=1e-5)
            batch = torch.stack([feats, feats.flip(0)])
            fused_batch = torch.stack([fused_feats, fused_feats.flip(0)])
            ref = model.decode(branch, batch, motions)
            out = fused.decode(branch, fused_batch, motions)
            for name in ("trajectory", "log_var", "attention"):
                a, b = getattr(ref, name), getattr(out, name)
                assert a.shape == b.shape, name
                assert torch.allclose(a, b, atol=1e-4, rtol=1e-4), (name, (a - b).abs().max())
            assert (ref.trajectory[0] - ref.trajectory[1]).abs().max() > 1e-3  # the two windows differ


def test_fused_planner_drives_the_same_plans_through_a_command_switch():
    model = trained_looking_vtgnet()
    plain, fused = TrajectoryPlanner(model), TrajectoryPlanner(model, fused=True)
    rng = np.random.default_rng(0)
    for t in range(40):
        image = rng.integers(0, 256, (88, 200, 3), dtype=np.uint8)
        command = 2 if t < 30 else 0
        args = (image, 0.5 * t, 0.02 * t, 0.01 * t, 7.0 + 0.05 * t, command)
        a, b = plain.step(*args), fused.step(*args)
        assert torch.allclose(a.trajectory, b.trajectory, atol=1e-4), (t, (a.trajectory - b.trajectory).abs().max())
        assert torch.allclose(a.log_var, b.log_var, atol=1e-4)
    assert fused.features.encoded_frames == plain.features.encoded_frames


def test_only_the_full_vtgnet_is_fused_and_the_agent_says_so(tmp_path):
    assert can_fuse(trained_looking_vtgnet())
    ablation = VTGNet(tiny_vtgnet_config(), variant=M1).eval()
    assert not can_fuse(ablation)
    with pytest.raises(ValueError, match="variant M0"):
        FusedVTGNet(ablation)
    from agents.closed_loop import TrajectoryAgent
    from agents.train.checkpoint import save_checkpoint

    full = save_checkpoint(tmp_path / "vtgnet.pt", "vtgnet", tiny_vtgnet_config(), VTGNet(tiny_vtgnet_config()))
    m1 = save_checkpoint(tmp_path / "m1.pt", "m1", tiny_vtgnet_config(), ablation)
    assert TrajectoryAgent(str(full)).fused                      # the default: fused where it can be
    assert not TrajectoryAgent(str(full), fused=False).fused
    assert not TrajectoryAgent(str(m1)).fused                    # an ablation drives unfused by default
    with pytest.raises(ValueError, match="fused=True needs the full VTGNet"):
        TrajectoryAgent(str(m1), fused=True)


def test_folds_equal_the_layers_they_replace():
    torch.manual_seed(0)
    conv, bn = nn.Conv2d(4, 6, 3, 2, 1, groups=2, bias=False), nn.BatchNorm2d(6)
    bn.running_mean.normal_()
    bn.running_var.uniform_(0.5, 2.0)
    bn.weight.data.normal_()
    bn.bias.data.normal_()
    bn.eval()
    x = torch.randn(3, 4, 9, 11)
    with torch.no_grad():
        assert torch.allclose(fold_conv_bn(conv, bn)(x), bn(conv(x)), atol=1e-5)
        lin, bn1 = nn.Linear(5, 7), nn.BatchNorm1d(7)
        bn1.running_mean.normal_()
        bn1.running_var.uniform_(0.5, 2.0)
        bn1.eval()
        w, b = fold_linear_bn(lin, bn1)
        v = torch.randn(4, 5)
        assert torch.allclose(v @ w.t() + b, bn1(lin(v)), atol=1e-5)
        chain = [nn.Linear(3, 8), nn.Linear(8, 4), nn.Linear(4, 6)]
        w, b = compose_linears(chain)
        assert torch.allclose(v[:, :3] @ w.t() + b, chain[2](chain[1](chain[0](v[:, :3]))), atol=1e-5)
    untracked = nn.BatchNorm2d(6, track_running_stats=False)
    with pytest.raises(ValueError, match="no running statistics"):
        fold_conv_bn(conv, untracked)


def test_bench_driving_times_the_fused_planner_on_the_released_model(capsys):
    from experiments.bench_driving import BenchDrivingConfig, run

    run(BenchDrivingConfig(steps=25))
    out = capsys.readouterr().out
    diffs = [float(line.rsplit(" ", 2)[-2]) for line in out.splitlines() if "largest plan difference" in line]
    assert len(diffs) == 2 and max(diffs) < 1e-3, out      # rolling buffer and fused agree with the naive pass
    assert "rolling buffer speedup:" in out and "fused speedup:" in out


def test_plan_jump_is_zero_for_a_consistent_plan_and_measures_a_shift():
    from agents.closed_loop.plan_signals import PlanJump

    v, dt = 8.0, 1 / 15
    times = dt * np.arange(2, 45, 2)
    straight = np.stack([np.zeros(22), v * times], axis=1)      # x right, y forward: straight on at v
    jump = PlanJump()
    assert jump.update(straight, 0.0, 0.0, 0.3) is None          # the first step has nothing to compare
    for k in range(1, 5):                                       # driving on along yaw 0.3 at v
        x, y = v * dt * k * np.cos(0.3), v * dt * k * np.sin(0.3)
        assert jump.update(straight, x, y, 0.3) < 1e-9
    shifted = straight + np.array([1.0, 0.0])                   # the next plan 1 m to the right
    x, y = v * dt * 5 * np.cos(0.3), v * dt * 5 * np.sin(0.3)
    assert abs(jump.update(shifted, x, y, 0.3) - 1.0) < 1e-9
    jump.reset()
    assert jump.update(straight, 0.0, 0.0, 0.0) is None
