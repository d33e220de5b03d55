import numpy as np
import pytest

from agents.metrics import (
    accelerations,
    displacement_by_horizon,
    driving_style,
    markdown_table,
    per_sample_metrics,
    summarize,
)

DT = 2 / 15


def _straight(v=10.0, n=2):
    k = np.arange(1, 23)
    traj = np.zeros((n, 22, 3))
    traj[..., 1] = v * DT * k
    traj[..., 2] = v
    return traj


def test_perfect_prediction_has_zero_errors():
    t = _straight()
    m = per_sample_metrics(t, t, v0=np.full(2, 10.0))
    for name in ("e_v", "e_acc", "e_ad", "e_x", "e_y", "e_fd"):
        assert np.allclose(m[name], 0)
    assert np.allclose(m["accel"], 0)


def test_errors_against_hand_computation():
    truth = _straight(n=1)
    pred = truth.copy()
    pred[..., 0] += 3.0               # 3 m to the right everywhere
    pred[..., 1] += 4.0               # 4 m further: 5 m displacement
    pred[0, :, 2] = 10.0 + 0.5 * np.arange(22) * DT * 15 / 2  # speeds ramp at 0.5*15/2 ... per point
    m = per_sample_metrics(pred, truth, v0=np.array([10.0]))
    assert m["e_x"][0] == pytest.approx(3.0) and m["e_y"][0] == pytest.approx(4.0)
    assert m["e_ad"][0] == pytest.approx(5.0) and m["e_fd"][0] == pytest.approx(5.0)
    dv = pred[0, :, 2] - 10.0
    assert m["e_v"][0] == pytest.approx(np.abs(dv).mean())
    acc = np.diff(np.concatenate([[10.0], pred[0, :, 2]])) / DT
    assert m["accel"][0] == pytest.approx(np.abs(acc).mean())
    assert m["e_acc"][0] == pytest.approx(np.abs(acc).mean())   # truth has zero acceleration


def test_accelerations_with_and_without_current_speed():
    v = np.array([[11.0, 12.0, 14.0]])
    assert np.allclose(accelerations(v, np.array([10.0]), 0.5), [[2, 2, 4]])
    assert np.allclose(accelerations(v, None, 0.5), [[2, 4]])


def test_groups_driving_style_and_horizon_curve():
    truth = np.concatenate([_straight(10.0, 2), _straight(5.0, 1)])
    pred = truth.copy()
    pred[2, :, 0] += 1.0
    ps = per_sample_metrics(pred, truth)
    rows = summarize(ps, np.array(["sun", "sun", "rain"], dtype=object))
    assert rows["sun"]["e_x"] == 0 and rows["rain"]["e_x"] == pytest.approx(1.0) and rows["sun"]["n"] == 2
    assert summarize(ps)["all"]["e_x"] == pytest.approx(1 / 3)
    ramp = np.zeros((1, 22, 3))
    ramp[0, :, 2] = 10 + np.arange(1, 23) * DT * 2.0   # constant 2 m/s^2 from v0 = 10
    style = driving_style(ramp, v0=np.array([10.0]))
    assert style["all"][0] == pytest.approx(2.0) and style["all"][1] == pytest.approx(0.0, abs=1e-9)
    times, mean, std = displacement_by_horizon(pred, truth)
    assert times[0] == pytest.approx(DT) and times[-1] == pytest.approx(22 * DT)
    assert np.allclose(mean, 1 / 3) and np.allclose(std, np.std([0, 0, 1]))
    table = markdown_table(rows, first="weather")
    assert "| rain |" in table and "**0.000**" in table and "E_ad (m)" in table


def test_shape_errors():
    with pytest.raises(ValueError, match="pred and target"):
        per_sample_metrics(np.zeros((2, 22, 3)), np.zeros((2, 22, 2)))
