"""The hazard watch (agents.hazard): the ground under each cell, the plan's corridor, the network's
training on a labelled fixture, the alarm rule and its use by the trajectory agent."""

import math

import numpy as np
import pytest
import torch

from agents.hazard.checkpoint import load_hazard_net, save_hazard_net
from agents.hazard.corridor import path_coordinates, stopping_reach_m
from agents.hazard.ground import ground_grid
from agents.hazard.model import CLASSES, HazardNet, HazardNetConfig, hazard_classes
from agents.hazard.train import HazardTrainConfig, run
from agents.hazard.watch import HazardWatch, HazardWatchOptions
from agents.train.checkpoint import CheckpointError, save_state
from agents_helpers import H, W, fixture_dataset, scratch_dir, single_thread  # noqa: F401
from test_agents_semantic import _with_semantic
from vtg_gym.agent import EpisodeDescription
from vtg_gym.render.labels import PEDESTRIAN, ROAD, SKY, VEHICLE
from vtg_gym.sensors.camera import CameraConfig
from vtg_gym.vehicles.spec import CAR, VEHICLES


def test_each_cell_meets_the_road_where_the_camera_ray_through_its_bottom_edge_does():
    cam = CameraConfig()  # 88x200, 90 degrees
    g = ground_grid((44, 100), cam, CAR.camera)
    # the optical axis (row 44 px: the bottom edge of cell 21) falls 8 degrees from 1.4 m
    axis = CAR.camera.forward_m + CAR.camera.height_m / math.tan(math.radians(8.0))
    assert g.forward_m[21, 49] == pytest.approx(axis * 1.0, rel=1e-3) and abs(g.right_m[21, 49]) < 0.2
    assert np.isnan(g.forward_m[:15]).all()              # above the horizon, or beyond 60 m
    col = g.forward_m[16:, 50]
    assert (np.diff(col) < 0).all() and col[-1] < 5.0   # lower cells lie nearer
    assert (g.right_m[30, 60:] > 0).all() and (g.right_m[30, :40] < 0).all()
    with pytest.raises(ValueError, match="one cell"):
        ground_grid((0, 4), cam, CAR.camera)


def test_path_coordinates_measure_along_and_off_the_plans_polyline():
    straight = np.stack([np.zeros(22), np.linspace(1, 22, 22)], 1)
    along, off = path_coordinates(np.array([[0.5, 10.0], [-3.0, 5.0], [0.0, 30.0]]), straight)
    np.testing.assert_allclose(along, [10.0, 5.0, 22.0])
    np.testing.assert_allclose(off, [0.5, 3.0, 8.0])
    at_rest = np.zeros((22, 2))  # a plan that stays: every point is its distance from the origin
    np.testing.assert_allclose(path_coordinates(np.array([[0.0, 4.0]]), at_rest)[1], [4.0])
    assert stopping_reach_m(10.0, 0.3, 6.0, 3.0) == pytest.approx(3.0 + 100 / 12 + 3.0)
    assert stopping_reach_m(-1.0, 0.3, 6.0, 3.0) == 3.0


def test_labels_keep_the_road_users_only():
    sem = np.array([[ROAD, SKY, PEDESTRIAN, VEHICLE]], np.uint8)
    assert hazard_classes(sem).tolist() == [[0, 0, CLASSES.index("pedestrian"), CLASSES.index("vehicle")]]
    net = HazardNet(HazardNetConfig(H, W, channels=(4, 8, 8)))
    assert net(torch.zeros(2, 3, H, W, dtype=torch.uint8)).shape == (2, len(CLASSES), H // 2, W // 2)
    with pytest.raises(ValueError, match="frames must be"):
        net(torch.zeros(1, 3, H + 2, W, dtype=torch.uint8))
    with pytest.raises(ValueError, match="three widths"):
        HazardNetConfig(channels=(4, 8))


@pytest.fixture(scope="module")
def hazard_run():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    data = _with_semantic(fixture_dataset(episodes=10))  # obstacles in train, val and test
    out = scratch_dir("hazard_run")
    cfg = HazardTrainConfig(data=(data,), out=str(out), input_height=H, input_width=W, epochs=3, batch_size=16,
                            lr=5e-3, threads=1)
    logs = []
    best = run(cfg, log=logs.append)
    torch.set_num_threads(before)
    return data, out, best, logs


def test_training_finds_the_fixtures_obstacles_and_resumes(hazard_run):
    data, out, best, logs = hazard_run
    net, info = load_hazard_net(best)
    # the fixture's red obstacle boxes are its vehicles, 13.5% of the validation episode's cells: calling
    # every cell a vehicle would score an IoU of 0.135; an untrained network finds none
    assert info["val"]["vehicle_recall"] > 0.8 and info["val"]["vehicle_iou"] > 0.2, info["val"]
    assert np.isnan(info["val"]["pedestrian_iou"])  # no walkers in the fixture: left out of the mean
    assert info["val"]["mean_iou"] == info["val"]["vehicle_iou"]
    assert any("test split" in line for line in logs)
    rows = (out / "log.csv").read_text().strip().splitlines()
    assert len(rows) == 4 and rows[0].startswith("epoch,train_loss,mean_iou")
    more = HazardTrainConfig(data=(data,), out=str(out), input_height=H, input_width=W, epochs=4, batch_size=16,
                             lr=5e-3, threads=1, resume=True)
    logs2 = []
    run(more, log=logs2.append)
    assert logs2[1].startswith("resumed after epoch 3") and len((out / "log.csv").read_text().strip().splitlines()) == 5
    with pytest.raises(FileExistsError, match="--resume"):
        run(HazardTrainConfig(data=(data,), out=str(out), input_height=H, input_width=W))
    with pytest.raises(ValueError, match="no semantic labels"):
        run(HazardTrainConfig(data=(fixture_dataset(),), out=str(scratch_dir("hazard_nolabels")),
                              input_height=H, input_width=W, epochs=1))


def test_a_checkpoint_of_another_model_is_refused(tmp_path):
    net = HazardNet(HazardNetConfig(H, W, channels=(4, 8, 8)))
    save_hazard_net(tmp_path / "h.pt", net, {})
    again, _ = load_hazard_net(tmp_path / "h.pt")
    x = torch.randint(0, 255, (1, 3, H, W), dtype=torch.uint8)
    torch.testing.assert_close(again(x), net.eval()(x), atol=2e-2, rtol=1e-2)  # half-precision weights
    save_state(tmp_path / "other.pt", "cilrs", {}, HazardNet(HazardNetConfig(H, W)).state_dict())
    with pytest.raises(CheckpointError, match="not a hazard network"):
        load_hazard_net(tmp_path / "other.pt")


class _Painted(HazardNet):
    """A network that 'sees' a pedestrian wherever the frame's red channel is 255."""

    def forward(self, frames):
        red = (frames[:, 0, ::2, ::2] == 255).float()
        logits = torch.zeros(len(frames), len(CLASSES), *red.shape[1:])
        logits[:, CLASSES.index("pedestrian")] = 20 * red - 10
        return logits


def _episode(vehicle=CAR):
    return EpisodeDescription(vehicle=vehicle, dt_s=1 / 15, camera=CameraConfig(), camera_enabled=True,
                              privileged_info=False, observation_space=None, action_space=None)


def _walker_at(row_px: int, col_px: int, height_px: int = 10) -> np.ndarray:
    """An 88x200 image with a 'walker' whose feet end at pixel row ``row_px`` (exclusive)."""
    img = np.zeros((88, 200, 3), np.uint8)
    img[max(row_px - height_px, 0):row_px, col_px - 2:col_px + 2, 0] = 255
    return img


def test_the_watch_brakes_for_a_walker_in_the_path_within_its_stopping_reach():
    opts = HazardWatchOptions(checkpoint="unused", confirm_steps=2, hold_s=0.2)  # never loaded
    watch = HazardWatch(_Painted(HazardNetConfig(channels=(4, 4, 4))), opts)
    with pytest.raises(RuntimeError, match="reset"):
        watch.update(np.zeros((88, 200, 3), np.uint8), np.zeros((22, 2)), 5.0, 1 / 15)
    watch.reset(_episode())
    path = np.stack([np.zeros(22), np.linspace(1.5, 33, 22)], 1)   # straight on at about 10 m/s
    near = _walker_at(52, 100)          # feet on the path about 9 m ahead of the origin
    g = watch.grid
    assert 7.0 < g.forward_m[25, 50] < 11.0
    beside = _walker_at(52, 190)        # the same distance, metres to the right: outside the corridor
    far = _walker_at(36, 100)           # in the path, about 20 m ahead: beyond the reach at 5 m/s
    assert not watch.update(near, path, 10.0, 1 / 15) and watch.last_hazard  # not confirmed yet
    assert watch.update(near, path, 10.0, 1 / 15) and watch.last_alarm
    assert watch.last_distance_m == pytest.approx(g.forward_m[25, 50] - CAR.length_m / 2, abs=0.6)
    assert watch.update(beside, path, 10.0, 1 / 15)                # the alarm holds 0.2 s ...
    for _ in range(3):
        alarm = watch.update(beside, path, 10.0, 1 / 15)
    assert not alarm and watch.last_distance_m is None            # ... then it is off
    watch.update(far, path, 5.0, 1 / 15)
    assert not watch.update(far, path, 5.0, 1 / 15) and watch.last_distance_m > 10.0
    watch.update(far, path, 16.0, 1 / 15)
    assert watch.update(far, path, 16.0, 1 / 15)                  # at 16 m/s the same walker is too near
    bad = dict(checkpoint="x")
    for key, value, match in (("classes", ("cyclist",), "choose among"), ("threshold", 1.0, "probability"),
                              ("decel_m_s2", 0.0, "decel"), ("confirm_steps", 0, "confirm")):
        with pytest.raises(ValueError, match=match):
            HazardWatchOptions(**{**bad, key: value})


def test_a_flat_find_on_the_road_is_not_a_road_user():
    watch = HazardWatch(_Painted(HazardNetConfig(channels=(4, 4, 4))), HazardWatchOptions(confirm_steps=1))
    watch.reset(_episode())
    path = np.stack([np.zeros(22), np.linspace(1.5, 33, 22)], 1)
    strip = np.zeros((88, 200, 3), np.uint8)
    strip[80:84, 80:120, 0] = 255       # 4 px tall, 5 m ahead: a 0.5 m thing there spans 14 px
    assert not watch.update(strip, path, 10.0, 1 / 15) and watch.last_distance_m is None
    strip[50:84, 98:102, 0] = 255       # the same with a walker's 34 px above it
    assert watch.update(strip, path, 10.0, 1 / 15) and watch.last_distance_m < 3.0
    rows = watch.grid.rows_spanned(1.0)
    assert rows[43, 50] > 2 * rows[25, 50] > 0     # nearer things span more rows


def test_a_long_stop_lets_go_until_the_hazard_clears():
    opts = HazardWatchOptions(confirm_steps=1, hold_s=0.0, max_hold_s=1.0)
    watch = HazardWatch(_Painted(HazardNetConfig(channels=(4, 4, 4))), opts)
    watch.reset(_episode())
    path = np.stack([np.zeros(22), np.linspace(0.5, 11, 22)], 1)
    near, empty = _walker_at(80, 100, 40), np.zeros((88, 200, 3), np.uint8)   # 2.6 m ahead of the front
    alarms = [watch.update(near, path, 0.0, 0.125) for _ in range(15)]   # 1 s at rest is the 8th step
    assert alarms[:8] == [True] * 7 + [False] and not any(alarms[8:]) and watch.released
    assert watch.update(near, path, 3.0, 0.125) is False          # still the same hazard: let go
    assert watch.update(empty, path, 3.0, 0.125) is False and not watch.released
    assert watch.update(near, path, 3.0, 0.125)                    # a new one alarms again
    never = HazardWatch(watch.net, HazardWatchOptions(confirm_steps=1, max_hold_s=0.0))
    never.reset(_episode())
    assert all(never.update(near, path, 0.0, 0.125) for _ in range(100))


def test_the_corridor_is_the_vehicles_own_width():
    opts = HazardWatchOptions(checkpoint="unused", confirm_steps=1, lateral_margin_m=0.0)
    watch = HazardWatch(_Painted(HazardNetConfig(channels=(4, 4, 4))), opts)
    path = np.stack([np.zeros(22), np.linspace(1.5, 33, 22)], 1)
    img = _walker_at(52, 110)   # about 0.8 m right of the path at 9 m
    watch.reset(_episode(CAR))
    assert watch.update(img, path, 10.0, 1 / 15)            # inside the car's 0.9 m half width
    watch.reset(_episode(VEHICLES["motorcycle"]))
    assert not watch.update(img, path, 10.0, 1 / 15)        # outside the motorcycle's 0.4 m


class _Always:
    """A stand-in watch that always (or never) alarms."""

    def __init__(self, alarm):
        self.last_alarm, self.last_distance_m = alarm, 1.0 if alarm else None

    def reset(self, episode):
        pass

    def update(self, image, path_xy, speed_m_s, dt_s):
        return self.last_alarm


def test_the_agent_brakes_hard_while_the_hazard_watch_alarms(tmp_path):
    from agents.registry import get as get_model
    from agents.train.checkpoint import save_checkpoint
    from agents_helpers import tiny_config
    from vtg_gym.agent import make_agent

    torch.manual_seed(0)
    cfg = tiny_config("vtgnet")
    ckpt = str(save_checkpoint(tmp_path / "vtg.pt", "vtgnet", cfg, get_model("vtgnet").make(cfg)))
    hazard = tmp_path / "hazard.pt"
    save_hazard_net(hazard, HazardNet(HazardNetConfig(channels=(4, 4, 4))), {})
    with pytest.raises(ValueError, match="unknown keys.*valid keys"):
        make_agent("vtgnet", checkpoint=ckpt, hazard={"checkpoint": str(hazard), "margin": 1.0})
    obs = {"image": np.random.default_rng(1).integers(0, 255, (32, 48, 3), dtype=np.uint8), "odometry": np.zeros(3),
           "speed": np.array([9.0]), "command": 2}
    agent = make_agent("vtgnet", checkpoint=ckpt, hazard={"checkpoint": str(hazard), "classes": ["vehicle"]})
    assert agent.hazard_watch.options.classes == ("vehicle",)
    agent.reset(_episode())
    agent.act(obs, {})
    s = agent.signals()
    assert set(s) >= {"hazard_m", "hazard_alarm"} and s["hazard_alarm"] in (0.0, 1.0)
    for alarm in (True, False):
        agent.hazard_watch = _Always(alarm)
        action = agent.act(obs, {})
        assert agent.signals()["hazard_alarm"] == float(alarm)
        if alarm:  # at 9 m/s, braking at 6 m/s^2 along the path: no throttle, a firm brake
            assert action[1] == 0.0 and action[2] > 0.3


def test_vtgnet_hazard_is_the_released_vtgnet_with_the_released_watch():
    from vtg_gym.agent import make_agent

    agent = make_agent("vtgnet_hazard", hazard={"lateral_margin_m": 0.3})
    assert agent.model_name == "vtgnet" and agent.hazard_watch.options.lateral_margin_m == 0.3
    assert agent.hazard_watch.options.classes == ("pedestrian", "vehicle")
    assert agent.hazard_watch.net.config.grid == (44, 100)  # the released network reads the camera's 88x200


def test_the_released_watch_finds_a_walker_standing_in_the_lane_5_m_ahead():
    from experiments.hazard_range import HazardRangeConfig, measure, to_markdown

    res = measure(HazardRangeConfig(distances=(5.0,), episodes=1, weathers=("clear_day",)))
    rows = {r["distance_m"]: r for r in res["rows"]}
    assert rows[0.0]["found"] == 0.0                       # nobody there: nothing found within 20 m
    assert rows[5.0]["found"] == 1.0 and abs(rows[5.0]["median_m"] - rows[5.0]["true_m"]) < 1.5
    assert "| 5 | 4.65 | 100% at" in to_markdown(res)
    with pytest.raises(ValueError, match="unknown weathers"):
        HazardRangeConfig(weathers=("snow",))
