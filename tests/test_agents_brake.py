"""The brake watch (agents.brake): its labels, its training on a fixture, and its use in the closed loop."""

import numpy as np
import pytest
import torch

from agents.brake.checkpoint import load_brake_net, save_brake_net
from agents.brake.labels import MIN_SPEED_M_S, brake_labels, horizon_point
from agents.brake.model import BrakeNet, BrakeNetConfig
from agents.brake.train import BrakeTrainConfig, run, scores
from agents.brake.watch import BrakeWatch
from agents.registry import get as get_model
from agents.train.checkpoint import CheckpointError, save_checkpoint
from agents.trajectory.spec import FUTURE_POINTS, POINT_DT_S
from agents_helpers import H, W, fixture_dataset, scratch_dir, single_thread, tiny_config  # noqa: F401
from vtg_gym.agent import EpisodeDescription, make_agent
from vtg_gym.sensors.camera import CameraConfig
from vtg_gym.vehicles.spec import VEHICLES

TINY_BRAKE = dict(input_height=H, input_width=W, width_mult=0.25, reduce_channels=8, hidden=16)


def _plan(speeds):
    plan = np.zeros((len(speeds), FUTURE_POINTS, 3), np.float32)
    plan[:, :, 2] = np.asarray(speeds, np.float32)
    return plan


def test_labels_mark_the_plans_that_halve_the_speed_within_a_second():
    assert (horizon_point() + 1) * POINT_DT_S >= 1.0 > horizon_point() * POINT_DT_S
    t = (np.arange(FUTURE_POINTS) + 1) * POINT_DT_S
    cruise = np.full(FUTURE_POINTS, 10.0)
    hard = np.maximum(10.0 - 6.0 * t, 0.0)     # 6 m/s^2: halved after 0.83 s
    gentle = np.maximum(10.0 - 2.5 * t, 0.0)   # the expert's comfortable braking: not halved in 1 s
    plan = np.stack([cruise, hard, gentle, np.zeros(FUTURE_POINTS)])[:, :, None] * np.array([0, 0, 1.0])
    moving, brake = brake_labels(plan, np.array([10.0, 10.0, 10.0, 0.5]))
    assert moving.tolist() == [True, True, True, False]
    assert brake.tolist() == [False, True, False, False]  # at rest: not a sample at all
    with pytest.raises(ValueError, match=r"plan must be \[T,22,3\]"):
        brake_labels(plan[:, :5], np.zeros(4))
    with pytest.raises(ValueError, match="speed_ratio"):
        brake_labels(plan, np.zeros(4), speed_ratio=1.5)
    with pytest.raises(ValueError, match="horizon"):
        horizon_point(9.0)


def test_scores_pick_the_threshold_of_the_best_f1():
    p = np.array([0.9, 0.8, 0.7, 0.2, 0.1])
    y = np.array([1, 1, 0, 1, 0], bool)
    s = scores(p, y)
    # the top 4 (precision 3/4, recall 1, F1 6/7) beat the top 2 (1, 2/3, F1 4/5)
    assert s["threshold"] == pytest.approx(0.15) and s["f1"] == pytest.approx(6 / 7)
    assert (s["precision"], s["recall"], s["false_alarm_rate"]) == (0.75, 1.0, 0.5)
    assert s["average_precision"] == pytest.approx((1 + 1 + 3 / 4) / 3)
    with pytest.raises(ValueError, match="both"):
        scores(p, np.zeros(5, bool))


def _trunk_checkpoint(name):
    torch.manual_seed(0)
    cfg = tiny_config("frame_planner")
    return str(save_checkpoint(scratch_dir(name) / "fp.pt", "frame_planner", cfg, get_model("frame_planner").make(cfg)))


def test_training_learns_the_fixtures_stops_and_resumes(single_thread):  # noqa: F811
    data = fixture_dataset(episodes=20, steps=300)
    out = scratch_dir("brake_train") / "run"
    cfg = dict(data=(data,), out=str(out), trunk=_trunk_checkpoint("brake_trunk"), threads=1)
    best = run(BrakeTrainConfig(epochs=2, **cfg), log=lambda _: None)
    net, threshold, info = load_brake_net(best)
    val = info["val"]
    assert 0 < threshold < 1 and val["threshold"] == pytest.approx(threshold)
    assert val["average_precision"] > 2 * val["brake_share"]  # far better than chance
    assert (net.config.input_height, net.config.input_width) == (H, W)
    with pytest.raises(FileExistsError, match="--resume"):
        run(BrakeTrainConfig(epochs=2, **cfg), log=lambda _: None)
    run(BrakeTrainConfig(epochs=3, resume=True, **cfg), log=lambda _: None)
    rows = (out / "log.csv").read_text().splitlines()
    assert [r.split(",")[0] for r in rows[1:]] == ["1", "2", "3"]
    with pytest.raises(ValueError, match="--data"):
        BrakeTrainConfig(out=str(out))
    few = dict(cfg, data=(fixture_dataset(episodes=2, steps=120),), out=str(out.parent / "few"))
    with pytest.raises(ValueError, match=r"the (train|val) split has 0 brake samples of \d+ moving ones: it needs both kinds"):
        run(BrakeTrainConfig(epochs=1, **few), log=lambda _: None)  # 2 short episodes: too few stops


def _brake_checkpoint(threshold):
    torch.manual_seed(0)
    path = scratch_dir("brake_ckpt") / "brake.pt"
    save_brake_net(path, BrakeNet(BrakeNetConfig(**TINY_BRAKE)), threshold, {"epoch": 1})
    return str(path)


def test_the_watch_alarms_only_while_moving_and_loads_only_its_own_files():
    path = _brake_checkpoint(0.5)
    watch = BrakeWatch.load(path, threshold=1e-9)
    watch.reset()
    image = np.random.default_rng(0).integers(0, 255, (88, 200, 3), dtype=np.uint8)  # resized to 32x48
    p = watch.update(image, 8.0, 2)
    assert 0 < p < 1 and watch.last_p == p
    assert watch.alarm(p, 8.0, 0.1) and not watch.alarm(p, MIN_SPEED_M_S - 0.1, 0.1)  # no hold: off at once
    held = BrakeWatch.load(path, threshold=1e-9, hold_s=0.25)
    assert held.alarm(p, 8.0, 0.1)
    slow = [held.alarm(p, 0.0, 0.1) for _ in range(4)]  # at rest it holds 0.25 s after the last alarm
    assert slow == [True, True, False, False]
    held.reset()
    assert not held.alarm(p, 0.0, 0.1)
    with pytest.raises(ValueError, match="hold"):
        BrakeWatch.load(path, hold_s=-1.0)
    assert BrakeWatch.load(path).threshold == pytest.approx(0.5)
    with pytest.raises(ValueError, match="probability"):
        BrakeWatch.load(path, threshold=1.5)
    with pytest.raises(CheckpointError, match="not a brake watch"):
        load_brake_net(_trunk_checkpoint("not_brake"))


def test_the_agent_brakes_hard_while_the_watch_alarms():
    torch.manual_seed(0)
    cfg = tiny_config("vtgnet")
    ckpt = str(save_checkpoint(scratch_dir("brake_agent") / "best.pt", "vtgnet", cfg, get_model("vtgnet").make(cfg)))
    with pytest.raises(ValueError, match="brake_checkpoint"):
        make_agent("vtgnet", checkpoint=ckpt, brake_threshold=0.5)
    image = np.random.default_rng(1).integers(0, 255, (32, 48, 3), dtype=np.uint8)
    obs = {"image": image, "odometry": np.zeros(3), "speed": np.array([9.0]), "command": 2}
    for threshold, alarms in ((1e-9, True), (1 - 1e-9, False)):
        agent = make_agent("vtgnet", checkpoint=ckpt, brake_checkpoint=_brake_checkpoint(0.5),
                           brake_threshold=threshold)
        agent.reset(EpisodeDescription(vehicle=VEHICLES["car"], dt_s=1 / 15, camera=CameraConfig(), camera_enabled=True,
                                       privileged_info=False, observation_space=None, action_space=None))
        action = agent.act(obs, {})
        s = agent.signals()
        assert s["brake_alarm"] == float(alarms) and 0 < s["brake_p"] < 1
        if alarms:  # at 9 m/s, braking at 6 m/s^2 along the path: no throttle, a firm brake
            assert action[1] == 0.0 and action[2] > 0.3
