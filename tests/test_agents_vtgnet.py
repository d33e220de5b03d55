import copy
import math

import numpy as np
import pytest
import torch

from agents import registry
from agents.trajectory.losses import heteroscedastic_loss, squared_error_loss, trajectory_loss
from agents.vtgnet import M1, M2, M3, VTGNet, VTGNetConfig
from agents_helpers import H, single_thread, tiny_config, tiny_vtgnet_config, W  # noqa: F401

pytestmark = pytest.mark.usefixtures("single_thread")


def _inputs(b=4, seed=0, dtype=torch.float32):
    g = torch.Generator().manual_seed(seed)
    images = torch.randint(0, 256, (b, 12, 3, H, W), generator=g, dtype=torch.uint8)
    motions = torch.randn(b, 12, 3, generator=g, dtype=dtype)
    return images, motions


def test_output_shapes_and_attention_sums_to_one():
    torch.manual_seed(0)
    model = VTGNet(tiny_vtgnet_config())
    images, motions = _inputs(6)
    traj, log_var, attention = model(images, motions, torch.tensor([0, 0, 1, 1, 2, 2]))
    assert traj.shape == (6, 22, 3) and log_var.shape == (6, 22, 3) and attention.shape == (6, 12)
    assert torch.allclose(attention.sum(dim=1), torch.ones(6), atol=1e-6)
    assert (attention >= 0).all()
    model.eval()
    _, _, att = model(images[:1], motions[:1], torch.tensor([2]))
    assert torch.allclose(att.sum(), torch.tensor(1.0), atol=1e-6)


def test_default_model_is_the_papers_topology():
    model = VTGNet()
    branch = model.branches[2]
    gen = branch.generator
    assert len(model.branches) == 3
    assert branch.encoder.trunk.num_bottlenecks == 17 and branch.encoder.fc.out_features == 512
    assert [m.out_features for m in gen.balance] == [32, 64, 128] and gen.balance[0].in_features == 3
    widths = [m.out_features for m in gen.attention if isinstance(m, torch.nn.Linear)]
    assert widths == [1024, 512, 128, 12] and gen.attention[0].in_features == 12 * 640
    assert isinstance(gen.attention[-1], torch.nn.Softmax)
    assert gen.lstm.input_size == 640 and gen.lstm.hidden_size == 256 and gen.lstm.num_layers == 3
    assert gen.trajectory_head[-1].out_features == 66 and gen.log_var_head[-1].out_features == 66


@pytest.mark.parametrize("variant,has_logvar,has_att", [(M1, False, True), (M2, False, False), (M3, False, False)])
def test_ablations(variant, has_logvar, has_att):
    torch.manual_seed(0)
    model = VTGNet(tiny_vtgnet_config(), variant)
    images, motions = _inputs(4)
    out = model(images, motions, torch.tensor([2, 2, 1, 1]))
    assert out.trajectory.shape == (4, 22, 3)
    assert (out.log_var is not None) == has_logvar and (out.attention is not None) == has_att
    if variant is M3:
        assert hasattr(model.branches[0].generator, "lstm_image") and hasattr(model.branches[0].generator, "lstm_motion")


@pytest.mark.parametrize("name", ["cnn_fc", "cnn_lstm", "cnnstate_fc"])
def test_baselines_shapes_and_inputs(name):
    torch.manual_seed(0)
    model = registry.get(name).make(tiny_config(name)).eval()
    images, motions = _inputs(3)
    out = model(images, motions, torch.tensor([0, 1, 2]))
    assert out.trajectory.shape == (3, 22, 3) and out.log_var is None and out.attention is None
    moved = model(images, motions + 5.0, torch.tensor([0, 1, 2])).trajectory
    uses_motion = not torch.allclose(out.trajectory, moved)
    assert uses_motion == (name == "cnnstate_fc")


def test_heteroscedastic_loss_against_hand_computation():
    pred = torch.zeros(1, 22, 3)
    target = torch.zeros(1, 22, 3)
    log_var = torch.zeros(1, 22, 3)
    pred[0, 0, 0], target[0, 0, 0], log_var[0, 0, 0] = 1.0, 3.0, math.log(2.0)   # (1-3)^2 / 2 -> 2, + log 2
    pred[0, 5, 2], target[0, 5, 2], log_var[0, 5, 2] = 2.0, 1.0, -1.0             # e^1 * 1, - 1
    expected = (0.5 * (0.5 * 4 + math.log(2.0)) + 0.5 * (math.e * 1.0 - 1.0)) / 66
    assert heteroscedastic_loss(pred, log_var, target).item() == pytest.approx(expected, rel=1e-6)
    assert squared_error_loss(pred, target).item() == pytest.approx(0.5 * (4 + 1) / 66, rel=1e-6)
    assert trajectory_loss(pred, None, target).item() == pytest.approx(0.5 * 5 / 66, rel=1e-6)
    # With log_var = 0 both losses agree.
    assert trajectory_loss(pred, torch.zeros_like(pred), target).item() == pytest.approx(0.5 * 5 / 66, rel=1e-6)


@pytest.mark.parametrize("command", [0, 1, 2])
def test_command_selects_the_branch_and_only_it_gets_gradients(command):
    torch.manual_seed(0)
    model = VTGNet(tiny_vtgnet_config())
    images, motions = _inputs(4)
    out = model(images, motions, torch.full((4,), command))
    trajectory_loss(out.trajectory, out.log_var, torch.ones(4, 22, 3)).backward()
    for c, branch in enumerate(model.branches):
        grads = [p.grad for p in branch.parameters()]
        if c == command:
            assert all(g is not None for g in grads) and sum(float(g.abs().sum()) for g in grads) > 0
        else:
            assert all(g is None for g in grads), f"branch {c} got gradients for command {command}"
    # Changing another branch's weights leaves the output alone; changing this one's does not.
    model.eval()
    before = model(images, motions, torch.full((4,), command)).trajectory
    with torch.no_grad():
        for p in model.branches[(command + 1) % 3].parameters():
            p.add_(1.0)
    assert torch.equal(before, model(images, motions, torch.full((4,), command)).trajectory)
    with torch.no_grad():
        model.branches[command].generator.trajectory_head[-1].bias.add_(1.0)
    assert not torch.allclose(before, model(images, motions, torch.full((4,), command)).trajectory)


def test_mixed_commands_route_each_sample_to_its_branch():
    torch.manual_seed(0)
    model = VTGNet(tiny_vtgnet_config()).eval()
    images, motions = _inputs(6)
    cmd = torch.tensor([2, 0, 1, 2, 0, 1])
    mixed = model(images, motions, cmd).trajectory
    for i in range(6):
        alone = model(images[i:i + 1], motions[i:i + 1], cmd[i:i + 1]).trajectory
        assert torch.allclose(mixed[i], alone[0], atol=1e-5)
    with pytest.raises(ValueError, match="command ids"):
        model(images, motions, torch.tensor([0, 1, 2, 3, 0, 1]))


def _overlapping_windows(b: int, n_frames: int, seed: int = 0):
    """Windows of consecutive samples t, t+2, ... of one clip: frames shared as in training."""
    g = torch.Generator().manual_seed(seed)
    frames = torch.randint(0, 256, (n_frames, 3, H, W), generator=g, dtype=torch.uint8)
    starts = torch.arange(b) * 2
    index = starts[:, None] + torch.arange(0, 24, 2)[None, :]
    assert int(index.max()) < n_frames
    return frames, index


def _loss_and_grads(model, frames, index, motions, target, cmd, shared: bool):
    model.zero_grad(set_to_none=True)
    out = model.forward_shared(frames, index, motions, cmd) if shared else model(frames[index], motions, cmd)
    loss = trajectory_loss(out.trajectory, out.log_var, target)
    loss.backward()
    return loss.detach(), {n: p.grad.clone() for n, p in model.named_parameters() if p.grad is not None}


@pytest.mark.parametrize("name", ["vtgnet", "m3", "cnn_lstm"])
def test_shared_frame_batching_equals_per_window(name):
    """Train mode (batch norm on batch statistics): float64 agrees to 1e-9; in float32 the shared path
    is as close to the float64 result as the per-window path is (both carry float32 rounding)."""
    torch.manual_seed(0)
    base = registry.get(name).make(tiny_config(name)).train()
    frames, index = _overlapping_windows(5, 40)
    assert torch.unique(index).numel() < index.numel() / 2  # the windows really share frames
    g = torch.Generator().manual_seed(1)
    motions = torch.randn(5, 12, 3, generator=g, dtype=torch.float64)
    target = torch.randn(5, 22, 3, generator=g, dtype=torch.float64) * 3
    cmd = torch.full((5,), 1)
    results = {}
    for dtype in (torch.float64, torch.float32):
        for shared in (False, True):
            model = copy.deepcopy(base).to(dtype)
            results[dtype, shared] = _loss_and_grads(model, frames, index, motions.to(dtype), target.to(dtype),
                                                     cmd, shared)
    (l64w, g64w), (l64s, g64s) = results[torch.float64, False], results[torch.float64, True]
    assert abs(float(l64w - l64s)) < 1e-9 * abs(float(l64w))
    assert g64w.keys() == g64s.keys() and len(g64w) > 20
    scale = max(float(g.abs().max()) for g in g64w.values())
    for n in g64w:
        assert torch.allclose(g64w[n], g64s[n], rtol=1e-7, atol=1e-9 * scale), n
    for n in g64w:  # float32: error of each path against float64, tensor by tensor
        err_w = float((results[torch.float32, False][1][n].double() - g64w[n]).abs().max())
        err_s = float((results[torch.float32, True][1][n].double() - g64w[n]).abs().max())
        assert err_s <= 4 * err_w + 1e-5 * scale, (n, err_s, err_w)
    l32w, l32s = float(results[torch.float32, False][0]), float(results[torch.float32, True][0])
    assert abs(l32w - l32s) < 1e-5 * abs(float(l64w))


def test_output_scale_maps_standardised_heads_to_units():
    torch.manual_seed(0)
    model = VTGNet(tiny_vtgnet_config()).eval()
    images, motions = _inputs(2)
    raw = model(images, motions, torch.tensor([2, 2]))
    mean, std = np.linspace(0, 30, 66), np.linspace(0.5, 4, 66)
    model.output_scale.set(mean, std)
    scaled = model(images, motions, torch.tensor([2, 2]))
    m, s = torch.tensor(mean, dtype=torch.float32).view(22, 3), torch.tensor(std, dtype=torch.float32).view(22, 3)
    assert torch.allclose(scaled.trajectory, raw.trajectory * s + m, atol=1e-5)
    assert torch.allclose(scaled.log_var, raw.log_var + 2 * torch.log(s), atol=1e-5)


@pytest.mark.parametrize("name", ["vtgnet", "m1", "m2", "m3", "cnn_fc", "cnn_lstm", "cnnstate_fc"])
def test_zero_init_heads_start_from_the_training_mean(name):
    """--zero-init-heads: before any step every model predicts the training mean trajectory (a smooth
    profile) whatever its input, and VTGNet the training variance; the output layers still get gradients."""
    torch.manual_seed(0)
    model = registry.get(name).make(tiny_config(name))
    mean, std = np.linspace(0, 30, 66), np.linspace(0.5, 4, 66)
    model.output_scale.set(mean, std)
    model.zero_init_outputs()
    images, motions = _inputs(4)
    command = torch.tensor([0, 0, 2, 2])
    model.eval()
    out = model(images, motions, command)
    m, s = torch.tensor(mean, dtype=torch.float32).view(22, 3), torch.tensor(std, dtype=torch.float32).view(22, 3)
    assert torch.allclose(out.trajectory, m.expand(4, 22, 3), atol=1e-5)
    if out.log_var is not None:
        assert torch.allclose(out.log_var, (2 * torch.log(s)).expand(4, 22, 3), atol=1e-5)
    model.train()
    out = model(images, motions, command)
    trajectory_loss(out.trajectory, out.log_var, m.expand(4, 22, 3) + 1.0).backward()
    for layer in model.branches[0].generator.output_layers():
        assert layer.weight.grad is not None and float(layer.weight.grad.abs().sum()) > 0


def test_training_mode_needs_two_samples_per_branch():
    model = VTGNet(tiny_vtgnet_config()).train()
    images, motions = _inputs(3)
    with pytest.raises(ValueError, match="at least 2 per branch"):
        model(images, motions, torch.tensor([0, 0, 1]))


def test_config_validation():
    with pytest.raises(ValueError, match="width_mult"):
        VTGNetConfig(width_mult=-1)
    with pytest.raises(ValueError, match="input size"):
        VTGNetConfig(input_height=8)


def test_attention_gain_scales_only_the_lstm_image_input():
    torch.manual_seed(0)
    cfg = tiny_vtgnet_config()
    model = VTGNet(cfg).eval()
    gen = model.branches[0].generator
    assert gen.attention_gain == 1.0  # the paper's
    seen = []
    gen.lstm.register_forward_hook(lambda m, args, out: seen.append(args[0].detach().clone()))
    images, motions = _inputs(2)
    command = torch.zeros(2, dtype=torch.long)
    _, _, att1 = model(images, motions, command)
    gen.attention_gain = 12.0
    _, _, att12 = model(images, motions, command)
    fi = cfg.feature_dim
    assert torch.allclose(att1, att12)  # the weights themselves are unchanged
    torch.testing.assert_close(seen[1][..., :fi], 12.0 * seen[0][..., :fi])
    torch.testing.assert_close(seen[1][..., fi:], seen[0][..., fi:])  # motion features untouched
    with pytest.raises(ValueError, match="attention_gain"):
        VTGNetConfig(attention_gain=0.0)
