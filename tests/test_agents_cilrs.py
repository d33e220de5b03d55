import numpy as np
import pytest
import torch

from agents import registry
from agents.cilrs import CILRS, cilrs_loss
from agents.data.offline import OfflineData
from agents.train.config import TrainConfig
from agents.train.loop import run_training
from agents.train.tasks import ControlTask
from agents_helpers import H, W, fixture_dataset, scratch_dir, single_thread, tiny_config  # noqa: F401

pytestmark = pytest.mark.usefixtures("single_thread")


def _model():
    torch.manual_seed(0)
    return CILRS(tiny_config("cilrs"))


def test_outputs_and_ranges():
    model = _model().eval()
    images = torch.randint(0, 256, (5, 3, H, W), dtype=torch.uint8)
    out = model(images, torch.tensor([0.0, 3.0, 6.0, 9.0, 12.0]), torch.tensor([0, 1, 2, 0, 1]))
    assert out.action.shape == (5, 3) and out.speed.shape == (5,)
    assert (out.action[:, 0].abs() <= 1).all() and ((out.action[:, 1:] >= 0) & (out.action[:, 1:] <= 1)).all()


@pytest.mark.parametrize("command", [0, 1, 2])
def test_command_selects_the_branch(command):
    model = _model().train()
    images = torch.randint(0, 256, (4, 3, H, W), dtype=torch.uint8)
    out = model(images, torch.full((4,), 5.0), torch.full((4,), command))
    cilrs_loss(out, torch.zeros(4, 3), torch.zeros(4), model.config).backward()
    for c, branch in enumerate(model.branches):
        got = [p.grad is not None and float(p.grad.abs().sum()) > 0 for p in branch.parameters()]
        assert all(got) if c == command else not any(got)
    assert all(p.grad is not None for p in model.speed_head.parameters())


def test_loss_against_hand_computation():
    model = _model()
    cfg = model.config
    from agents.cilrs.model import ControlOutput

    out = ControlOutput(torch.tensor([[0.5, 0.2, 0.0]]), torch.tensor([3.0]), torch.tensor([0.4]))
    loss = cilrs_loss(out, torch.tensor([[0.0, 0.6, 1.0]]), torch.tensor([0.0]), cfg)
    action = 0.5 * 0.5 + 0.45 * 0.4 + 0.05 * 1.0
    assert float(loss) == pytest.approx(0.95 * action + 0.05 * 0.4)


def test_cilrs_and_cilrs_pp_select_different_samples_with_expert_labels():
    path = fixture_dataset()
    data = OfflineData(path, (H, W), seed=0)
    free = ControlTask(TrainConfig(model="cilrs", data=path, out="x", recovery_margin_s=2.0), "noise_free")
    full = ControlTask(TrainConfig(model="cilrs_pp", data=path, out="x"), "all")
    assert registry.get("cilrs").samples == "noise_free" and registry.get("cilrs_pp").samples == "all"
    ep = data.split("train")[0]
    mask = free.mask(ep)
    noisy = np.flatnonzero(ep.noise)
    assert not mask[noisy].any()
    after = noisy[-1] + 1
    assert not mask[after:after + 29].any() or after + 29 > len(ep)  # 2 s of recovery left out too
    assert full.mask(ep).all()
    pairs_free = sum(len(b) for b in free.plan(data, "train", 0))
    pairs_full = sum(len(b) for b in full.plan(data, "train", 0))
    assert pairs_free < pairs_full
    batch = full.batch(data, full.plan(data, "train", 0)[0])
    for (e, t), a in zip(zip(batch.episode, batch.step), batch.action.numpy()):
        assert np.allclose(a, data.episodes[e].expert_action[t])   # labels: the un-noised expert action


def test_cilrs_trains_through_the_same_entry_point():
    out = scratch_dir("cilrs")
    result = run_training(TrainConfig(model="cilrs_pp", data=fixture_dataset(), out=str(out), epochs=2,
                                      batch_size=16, progress=False), tiny_config("cilrs_pp"), log=lambda *_: None)
    assert result.epochs == 2 and (out / "best.pt").exists()
    assert result.history[1]["train_loss"] < result.history[0]["train_loss"]
