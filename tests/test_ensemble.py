"""agents/driving/ensemble.py: other models' plans beside the one driven, and the agent's ensemble_spread_m."""

import numpy as np
import pytest
import torch

from agents.closed_loop.drivers import TrajectoryAgent
from agents.driving.ensemble import EnsemblePlanner
from agents.train.checkpoint import save_checkpoint
from agents.trajectory.output import TrajectoryOutput
from agents.vtgnet import VTGNet
from agents_helpers import scratch_dir, single_thread, tiny_vtgnet_config  # noqa: F401
from vtg_gym.agent import EpisodeDescription
from vtg_gym.sensors.camera import CameraConfig
from vtg_gym.vehicles.spec import VEHICLES

pytestmark = pytest.mark.usefixtures("single_thread")


class _Fixed:
    """A member that plans the same (22, 3) trajectory every step and counts its calls."""

    def __init__(self, plan: np.ndarray):
        self.plan = torch.tensor(plan[None], dtype=torch.float32)
        self.steps = self.resets = 0

    def reset(self) -> None:
        self.resets += 1

    def step(self, *args) -> TrajectoryOutput:
        self.steps += 1
        return TrajectoryOutput(self.plan.clone(), None, None)


def _straight(x: float) -> np.ndarray:
    t = np.arange(1, 23) * 2 / 15
    return np.stack([np.full_like(t, x), 8.0 * t, np.full_like(t, 8.0)], axis=1)


def test_the_first_members_plan_is_driven_and_the_spread_is_the_members_std():
    a, b, c = _Fixed(_straight(0.0)), _Fixed(_straight(2.0)), _Fixed(_straight(4.0))
    ens = EnsemblePlanner([a, b, c])
    assert ens.last_spread_m is None
    out = ens.step(None, 0.0, 0.0, 0.0, 8.0, 2)
    torch.testing.assert_close(out.trajectory, a.plan)
    # x: 0, 2, 4 -> std 2 (unbiased); y agrees -> 0; the mean over both axes: 1
    assert ens.last_spread_m == pytest.approx(1.0)
    ens.reset()
    assert (a.resets, b.resets, c.resets, a.steps, c.steps) == (1, 1, 1, 1, 1) and ens.last_spread_m is None
    same = EnsemblePlanner([_Fixed(_straight(1.0)), _Fixed(_straight(1.0))])
    same.step(None, 0.0, 0.0, 0.0, 8.0, 2)
    assert same.last_spread_m == pytest.approx(0.0)


def test_one_member_is_no_ensemble():
    with pytest.raises(ValueError, match="at least 2 members"):
        EnsemblePlanner([_Fixed(_straight(0.0))])


def _checkpoint(name: str, seed: int) -> str:
    torch.manual_seed(seed)
    cfg = tiny_vtgnet_config()
    return str(save_checkpoint(scratch_dir(name) / "vtgnet.pt", "vtgnet", cfg, VTGNet(cfg).eval()))


def _act(agent: TrajectoryAgent) -> np.ndarray:
    agent.reset(EpisodeDescription(vehicle=VEHICLES["car"], dt_s=1 / 15, camera=CameraConfig(), camera_enabled=True,
                                   privileged_info=False, observation_space=None, action_space=None))
    image = np.random.default_rng(0).integers(0, 255, (24, 40, 3), dtype=np.uint8)
    obs = {"image": image, "speed": np.array([5.0]), "command": 2, "odometry": np.zeros(3)}
    return agent.act(obs, {})


def test_the_agent_traces_the_spread_and_drives_as_without():
    first, other = _checkpoint("ens_a", 0), _checkpoint("ens_b", 1)
    alone = TrajectoryAgent(first)
    action = _act(alone)
    assert "ensemble_spread_m" not in alone.signals()
    agent = TrajectoryAgent(first, ensemble_checkpoints=[other])
    np.testing.assert_allclose(_act(agent), action, atol=1e-6)  # the driving is the first member's
    np.testing.assert_allclose(agent.last_plan, alone.last_plan, atol=1e-6)
    assert agent.signals()["ensemble_spread_m"] > 1e-4  # two inits plan apart
    twin = TrajectoryAgent(first, ensemble_checkpoints=[first])
    _act(twin)
    assert twin.signals()["ensemble_spread_m"] < 1e-6


def test_bad_ensembles_are_refused():
    path = _checkpoint("ens_a", 0)
    with pytest.raises(ValueError, match="list of checkpoint paths"):
        TrajectoryAgent(path, ensemble_checkpoints=path)
    with pytest.raises(ValueError, match="pick one"):
        TrajectoryAgent(path, ensemble_checkpoints=[path], mc_dropout_samples=4)


def test_the_mean_drive_returns_the_mean_plan_with_the_mixtures_variance():
    a, b = _Fixed(_straight(0.0)), _Fixed(_straight(2.0))
    a.plan_lv, b.plan_lv = torch.zeros(1, 22, 3), torch.full((1, 22, 3), float(np.log(3.0)))
    a.step = lambda *args: TrajectoryOutput(a.plan.clone(), a.plan_lv, None)
    b.step = lambda *args: TrajectoryOutput(b.plan.clone(), b.plan_lv, None)
    out = EnsemblePlanner([a, b], drive="mean").step(None, 0.0, 0.0, 0.0, 8.0, 2)
    torch.testing.assert_close(out.trajectory, torch.tensor(_straight(1.0)[None], dtype=torch.float32))
    var = torch.exp(out.log_var)
    # x: mean of the variances (1 + 3) / 2 = 2, plus the means' spread about 1: 1 -> 3; y and v agree -> 2
    torch.testing.assert_close(var[0, :, 0], torch.full((22,), 3.0))
    torch.testing.assert_close(var[0, :, 1:], torch.full((22, 2), 2.0))
    assert EnsemblePlanner([_Fixed(_straight(0.0)), b], drive="mean").step(None, 0, 0, 0, 8, 2).log_var is None


def test_the_agent_drives_the_mean_plan_when_asked():
    first, other = _checkpoint("ens_a", 0), _checkpoint("ens_b", 1)
    agent = TrajectoryAgent(first, ensemble_checkpoints=[other], ensemble_drive="mean")
    _act(agent)
    plans = [TrajectoryAgent(c) for c in (first, other)]
    for p in plans:
        _act(p)
    np.testing.assert_allclose(agent.last_plan, 0.5 * (plans[0].last_plan + plans[1].last_plan), atol=1e-5)
    with pytest.raises(ValueError, match="valid: first, mean"):
        TrajectoryAgent(first, ensemble_checkpoints=[other], ensemble_drive="median")
    with pytest.raises(ValueError, match="needs ensemble_checkpoints"):
        TrajectoryAgent(first, ensemble_drive="mean")


def test_the_mean_path_drive_keeps_the_first_members_speeds():
    a, b = _Fixed(_straight(0.0)), _Fixed(_straight(2.0))
    b.plan[..., 2] = 2.0  # the second member plans to slow to 2 m/s
    out = EnsemblePlanner([a, b], drive="mean_path").step(None, 0.0, 0.0, 0.0, 8.0, 2)
    np.testing.assert_allclose(out.trajectory[0, :, 0].numpy(), 1.0)              # the mean path
    np.testing.assert_allclose(out.trajectory[0, :, 1:].numpy(), a.plan[0, :, 1:].numpy())  # y agrees; v: a's 8 m/s
    assert out.log_var is None  # the members predict no variance here
    mean = EnsemblePlanner([a, b], drive="mean").step(None, 0.0, 0.0, 0.0, 8.0, 2)
    np.testing.assert_allclose(mean.trajectory[0, :, 2].numpy(), 5.0)             # the mean drive averages speeds


def test_the_safe_stop_brakes_while_the_ensemble_disagrees():
    first, other = _checkpoint("ens_a", 0), _checkpoint("ens_b", 1)
    watch = TrajectoryAgent(first, ensemble_checkpoints=[other])
    driven = _act(watch)
    spread = watch.signals()["ensemble_spread_m"]
    for threshold, stops in ((0.5 * spread, True), (2.0 * spread, False)):
        agent = TrajectoryAgent(first, ensemble_checkpoints=[other], safe_stop_spread_m=threshold)
        action = _act(agent)
        assert agent.signals()["safe_stop"] == float(stops)
        if stops:  # at 5 m/s the stop brakes, whatever the untrained plan asks
            assert action[1] == 0.0 and action[2] > 0.0
        else:
            np.testing.assert_allclose(action, driven, atol=1e-6)
    with pytest.raises(ValueError, match="ensemble_checkpoints or mc_dropout_samples"):
        TrajectoryAgent(first, safe_stop_spread_m=1.0)
    with pytest.raises(ValueError, match="safe_stop_spread_m must be >= 0"):
        TrajectoryAgent(first, ensemble_checkpoints=[other], safe_stop_spread_m=-1.0)


def test_the_min_speed_drive_keeps_the_first_path_at_the_slowest_speeds():
    a, b = _Fixed(_straight(0.0)), _Fixed(_straight(2.0))
    b.plan[0, 11:, 2] = 1.0  # the second member stops in its second half; the first drives on at 8 m/s
    a.plan[0, :3, 2] = 6.0   # and the first is slower at its start
    out = EnsemblePlanner([a, b], drive="min_speed").step(None, 0.0, 0.0, 0.0, 8.0, 2)
    np.testing.assert_allclose(out.trajectory[0, :, :2].numpy(), a.plan[0, :, :2].numpy())  # the first's path
    np.testing.assert_allclose(out.trajectory[0, :, 2].numpy(), [6.0] * 3 + [8.0] * 8 + [1.0] * 11)


def test_the_agents_safe_stop_lets_go_after_max_hold_s_at_rest():
    first, other = _checkpoint("ens_a", 0), _checkpoint("ens_b", 1)
    agent = TrajectoryAgent(first, ensemble_checkpoints=[other], safe_stop_spread_m=1e-6, safe_stop_max_hold_s=0.19)
    _act(agent)  # the reset and a first step at 5 m/s: stopping
    assert agent.signals()["safe_stop"] == 1.0
    image = np.random.default_rng(0).integers(0, 255, (24, 40, 3), dtype=np.uint8)
    rest = {"image": image, "speed": np.array([0.0]), "command": 2, "odometry": np.zeros(3)}
    stops = []
    for _ in range(5):
        agent.act(rest, {})
        stops.append(agent.signals()["safe_stop"])
    assert stops == [1.0, 1.0, 0.0, 0.0, 0.0]  # the 3rd step at rest reaches 0.19 s at 15 Hz; then it drives the plan
