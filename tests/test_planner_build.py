"""agents/driving/build.py (the agent's planners from its options) and plan_signals.PlanSigma."""

import numpy as np
import pytest
import torch

from agents.closed_loop.plan_signals import NEAR_POINTS, PlanSigma
from agents.driving.build import PlannerOptions, build_planner, build_planner_beside
from agents.driving.ensemble import EnsemblePlanner
from agents.driving.mc_dropout import McDropoutPlanner
from agents.driving.planner import TrajectoryPlanner
from agents.train.checkpoint import save_checkpoint
from agents.vtgnet import VTGNet
from agents_helpers import scratch_dir, single_thread, tiny_vtgnet_config  # noqa: F401

pytestmark = pytest.mark.usefixtures("single_thread")


def _checkpoint(name: str, seed: int) -> str:
    torch.manual_seed(seed)
    cfg = tiny_vtgnet_config(feature_dropout=0.2)
    return str(save_checkpoint(scratch_dir(name) / "vtgnet.pt", "vtgnet", cfg, VTGNet(cfg).eval()))


def test_bad_option_combinations_are_refused_before_any_checkpoint_is_read():
    with pytest.raises(ValueError, match="list of checkpoint paths"):
        PlannerOptions(ensemble_checkpoints="a.pt")
    with pytest.raises(ValueError, match="pick one"):
        PlannerOptions(ensemble_checkpoints=("a.pt",), mc_dropout_samples=4)
    with pytest.raises(ValueError, match="valid: first, mean"):
        PlannerOptions(ensemble_checkpoints=("a.pt",), ensemble_drive="median")
    with pytest.raises(ValueError, match="needs ensemble_checkpoints"):
        PlannerOptions(ensemble_drive="mean")
    with pytest.raises(ValueError, match="unfused model"):
        PlannerOptions(mc_dropout_samples=4, fused=True)


def test_the_spread_signal_is_named_by_the_options():
    assert PlannerOptions().spread_signal is None
    assert PlannerOptions(mc_dropout_samples=4).spread_signal == "mc_spread_m"
    assert PlannerOptions(ensemble_checkpoints=["a.pt"]).ensemble_checkpoints == ("a.pt",)
    assert PlannerOptions(ensemble_checkpoints=["a.pt"]).spread_signal == "ensemble_spread_m"


def test_each_option_builds_its_planner():
    first, other = _checkpoint("build_a", 0), _checkpoint("build_b", 1)
    plain = build_planner(first, PlannerOptions(fused=False))
    assert type(plain.planner) is TrajectoryPlanner and not plain.fused
    assert not hasattr(plain.planner, "last_spread_m")  # a single plan: no spread to read
    assert plain.model_name == "vtgnet"
    mc = build_planner(first, PlannerOptions(mc_dropout_samples=3))
    assert isinstance(mc.planner, McDropoutPlanner) and not mc.fused and hasattr(mc.planner, "last_spread_m")
    ens = build_planner(first, PlannerOptions(fused=False, ensemble_checkpoints=[other]))
    assert isinstance(ens.planner, EnsemblePlanner) and len(ens.planner.members) == 2
    assert hasattr(ens.planner, "last_spread_m")
    speed, name = build_planner_beside(other, PlannerOptions(fused=False))
    assert type(speed) is TrajectoryPlanner and name == "vtgnet"


def test_plan_sigma_reads_the_log_variances():
    log_var = torch.zeros(1, 22, 3)
    log_var[0, :, 0] = float(np.log(4.0))          # sigma x 2 m
    log_var[0, NEAR_POINTS:, 0] = float(np.log(16.0))  # 4 m beyond the first 1.5 s
    log_var[0, :, 2] = float(np.log(9.0))          # sigma v 3 m/s
    s = PlanSigma.from_log_var(log_var)
    assert s.lateral_m == pytest.approx(2.0)
    assert s.speed_m_s == pytest.approx(3.0)
    np.testing.assert_allclose(s.per_point_m[:NEAR_POINTS], 1.5)  # (2 + 1) / 2
    np.testing.assert_allclose(s.per_point_m[NEAR_POINTS:], 2.5)  # (4 + 1) / 2
    assert s.mean_m == pytest.approx((1.5 * NEAR_POINTS + 2.5 * (22 - NEAR_POINTS)) / 22)
