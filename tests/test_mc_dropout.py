"""agents/driving/mc_dropout.py: Monte Carlo dropout beside the plan, and the agent's mc_spread_m signal."""

import numpy as np
import pytest
import torch

from agents.closed_loop.drivers import TrajectoryAgent
from agents.driving.mc_dropout import McDropoutPlanner
from agents.driving.planner import TrajectoryPlanner
from agents.train.checkpoint import save_checkpoint
from agents.vtgnet import VTGNet
from agents_helpers import scratch_dir, single_thread, tiny_vtgnet_config  # noqa: F401
from vtg_gym.agent import EpisodeDescription
from vtg_gym.sensors.camera import CameraConfig
from vtg_gym.vehicles.spec import VEHICLES

pytestmark = pytest.mark.usefixtures("single_thread")


def _config(dropout: float = 0.2):
    return tiny_vtgnet_config(feature_dropout=dropout, attention_gain=12.0)


def _model(dropout: float = 0.2) -> VTGNet:
    """A tiny untrained VTGNet whose plan depends on its frames: an untrained trunk pools to about
    1e-7 (masks on it draw nothing), so the trunk is replaced by the frame's first pixels, and the
    projections are scaled up 30x (three untrained LSTM layers pass about 1e-4 of a change on)."""
    torch.manual_seed(0)
    model = VTGNet(_config(dropout)).eval()
    with torch.no_grad():
        for b in model.branches:
            b.encoder.fc.weight.mul_(30.0)
    return _pixel_trunk(model)


def _pixel_trunk(model: VTGNet) -> VTGNet:
    for b in model.branches:
        width = b.encoder.pooled_dim
        b.encoder.pooled = lambda images, weight=None, width=width: images.flatten(1)[:, :width].float()
    return model


def _drive(planner, steps: int = 6, seed: int = 0) -> tuple[list[torch.Tensor], list[float]]:
    rng = np.random.default_rng(seed)
    planner.reset()
    plans, spreads = [], []
    for k in range(steps):
        image = rng.integers(0, 255, (24, 40, 3), dtype=np.uint8)
        plans.append(planner.step(image, 0.0, 0.5 * k, 0.0, 7.5, 2).trajectory)
        spreads.append(getattr(planner, "last_spread_m", None))
    return plans, spreads


def test_the_plan_is_the_usual_one_and_the_spread_comes_from_the_masks():
    model = _model()
    plain, _ = _drive(TrajectoryPlanner(model))
    mc = McDropoutPlanner(model, samples=8, seed=0)
    plans, spreads = _drive(mc)
    for a, b in zip(plain, plans):  # dropout off for the plan driven
        torch.testing.assert_close(a, b, atol=1e-5, rtol=1e-5)
    assert all(s > 1e-5 for s in spreads), spreads  # float noise is about 1e-9
    assert _drive(mc)[1] == spreads  # reset reseeds the masks: the same episode, the same spread
    assert _drive(McDropoutPlanner(model, samples=8, seed=1))[1] != spreads
    weak = model
    for b in weak.branches:
        b.encoder.dropout.p = 0.01
    assert np.mean(_drive(McDropoutPlanner(weak, samples=8, seed=0))[1]) < 0.5 * np.mean(spreads)


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="at least 2 samples"):
        McDropoutPlanner(_model(), samples=1)
    with pytest.raises(ValueError, match="no feature dropout"):
        McDropoutPlanner(_model(dropout=0.0))


def test_the_agent_traces_the_spread():
    path = str(save_checkpoint(scratch_dir("mc") / "vtgnet.pt", "vtgnet", _config(), _model()))
    with pytest.raises(ValueError, match="unfused model"):
        TrajectoryAgent(path, mc_dropout_samples=4, fused=True)
    agent = TrajectoryAgent(path, mc_dropout_samples=4)
    assert not agent.fused and isinstance(agent.planner, McDropoutPlanner)
    _pixel_trunk(agent.model)
    agent.reset(EpisodeDescription(vehicle=VEHICLES["car"], dt_s=1 / 15, camera=CameraConfig(), camera_enabled=True,
                                   privileged_info=False, observation_space=None, action_space=None))
    image = np.random.default_rng(0).integers(0, 255, (24, 40, 3), dtype=np.uint8)
    obs = {"image": image, "speed": np.array([5.0]), "command": 2, "odometry": np.zeros(3)}
    agent.act(obs, {})
    assert agent.signals()["mc_spread_m"] > 1e-5
    assert "mc_spread_m" not in TrajectoryAgent(path).signals()
