import math

import numpy as np
import torch
import pytest

from vtg_gym.geometry import from_body_frame, to_body_frame
from agents.data.offline import OfflineData
from agents.data.splits import split_episodes, split_sizes
from agents.data.windows import episode_windows, noise_overlap, recent_noise
from agents.train.config import TrainConfig
from agents.train.tasks import TrajectoryTask
from agents_helpers import fixture_dataset, H, single_thread, W  # noqa: F401

pytestmark = pytest.mark.usefixtures("single_thread")


def test_body_frame_convention_x_right_y_forward():
    # Heading north (yaw = +90 deg): a point to the east is to the right, one to the north ahead.
    assert np.allclose(to_body_frame([1.0, 0.0], [0.0, 0.0], math.pi / 2), [1.0, 0.0])
    assert np.allclose(to_body_frame([0.0, 2.0], [0.0, 0.0], math.pi / 2), [0.0, 2.0])
    # Heading east: north is to the left (negative x).
    assert np.allclose(to_body_frame([5.0, 3.0], [5.0, 0.0], 0.0), [-3.0, 0.0])
    pts = np.random.default_rng(0).normal(size=(10, 2)) * 20
    back = from_body_frame(to_body_frame(pts, [3.0, -2.0], 0.7), [3.0, -2.0], 0.7)
    assert np.allclose(back, pts)


def _straight(n=120, v=10.0, dt=1 / 15, yaw=0.3):
    s = v * dt * np.arange(n)
    pos = np.stack([s * np.cos(yaw), s * np.sin(yaw), np.zeros(n)], axis=1)
    return pos, np.full(n, yaw), np.full(n, v)


def test_windows_of_a_straight_drive():
    pos, yaw, speed = _straight()
    w = episode_windows(pos, yaw, speed, np.zeros(len(yaw), bool))
    t = 40
    assert w.valid[t] and w.valid[0] and w.valid[len(yaw) - 45] and not w.valid[len(yaw) - 44]
    step = 10.0 / 15
    assert np.allclose(w.future[t, :, 0], 0, atol=1e-9)
    assert np.allclose(w.future[t, :, 1], step * np.arange(2, 45, 2), atol=1e-5)
    assert np.allclose(w.motions[t, :, 1], step * np.arange(-22, 1, 2), atol=1e-5)
    assert np.allclose(w.motions[t, -1], [0, 0, 10.0])
    assert np.allclose(w.future[t, :, 2], 10.0)
    # Early in the episode the past is clamped to step 0, as the driving planner's history is.
    assert np.allclose(w.motions[5, :9, 1], -5 * step) and np.allclose(w.motions[5, 9:, 1], step * np.arange(-4, 1, 2))
    assert np.allclose(w.motions[0, :, :2], 0)


def test_left_turn_goes_to_negative_x():
    n, v, dt, r = 120, 6.0, 1 / 15, 12.0
    ang = v * dt * np.arange(n) / r              # counter-clockwise circle: a left turn
    pos = np.stack([r * np.sin(ang), r * (1 - np.cos(ang)), np.zeros(n)], axis=1)
    w = episode_windows(pos, ang, np.full(n, v), np.zeros(n, bool))
    assert (w.future[40, 5:, 0] < 0).all() and (w.future[40, :, 1] > 0).all()
    assert (w.motions[40, :-1, 0] < 0).all()     # the past also curves to the left of the current heading


def test_noise_overlap_masks_the_future_window_and_keeps_recovery():
    noise = np.zeros(200, bool)
    noise[100:108] = True
    overlap = noise_overlap(noise)
    assert overlap[56] and overlap[107] and not overlap[55] and not overlap[108]
    pos, yaw, speed = _straight(200)
    w = episode_windows(pos, yaw, speed, noise)
    assert not w.valid[56:108].any()
    assert w.valid[108] and w.valid[55]          # right after the perturbation: recovery data, kept
    assert (w.in_range & w.noise_overlap).sum() == 52
    recent = recent_noise(noise, margin=30)
    assert recent[100] and recent[137] and not recent[138] and not recent[99]


def test_split_is_by_episode_seeded_and_7_1_2():
    groups = ["a", "b", "c", "d", "e"] * 6
    s = split_episodes(groups, seed=3)
    assert [len(s[k]) for k in ("train", "val", "test")] == [21, 3, 6]
    assert sorted(s["train"] + s["val"] + s["test"]) == list(range(30))
    assert s == split_episodes(groups, seed=3)
    assert s != split_episodes(groups, seed=4)
    assert {groups[i] for i in s["test"]} == set("abcde")   # stratified: every weather is tested
    assert split_sizes(5, (0.7, 0.1, 0.2)) == [3, 1, 1]
    assert split_sizes(10, (7, 1, 2)) == [7, 1, 2]
    with pytest.raises(ValueError, match="three non-negative"):
        split_sizes(10, (1, 2))


@pytest.mark.parametrize("labels", ["future", "plan"])
def test_offline_data_and_printed_statistics(labels):
    path = fixture_dataset()
    data = OfflineData(path, (H, W), seed=0)
    assert sorted(i for idx in data.splits.values() for i in idx) == list(range(5))
    ep = data.episodes[data.splits["train"][0]]
    assert ep.frames.shape == (len(ep), 3, H, W)
    assert ep.plan.shape == (len(ep), 22, 3)
    task = TrajectoryTask(TrainConfig(model="vtgnet", data=path, out="unused", labels=labels), "trajectory")
    text = task.describe(data)
    rows = ["command turn_left", "command turn_right", "command keep_straight"]
    for row in rows + (["masked: noise in future"] if labels == "future" else []):
        assert row in text
    assert ("masked: noise in future" in text) == (labels == "future")
    for weather in data.weathers():
        assert f"weather {weather}" in text
    # future labels: windows clean of noise; plans: every step (perturbed ones too)
    train_valid = sum(int(e.windows.valid.sum()) if labels == "future" else len(e) for e in data.split("train"))
    straight_line = next(line for line in text.splitlines() if "keep_straight" in line)
    left = next(line for line in text.splitlines() if "turn_left" in line)
    right = next(line for line in text.splitlines() if "turn_right" in line)
    assert sum(int(line.split()[2]) for line in (straight_line, left, right)) == train_valid


def test_frames_resize_to_the_network_input():
    data = OfflineData(fixture_dataset(), (20, 30), seed=0, frame_splits=("test",))
    test_ep = data.split("test")[0]
    assert test_ep.frames.shape[1:] == (3, 20, 30)
    assert data.split("train")[0].frames is None


def test_frame_cache_serves_the_same_frames_and_never_a_stale_episode(tmp_path):
    from agents.data.synthetic import SyntheticConfig, write_fixture
    from vtg_gym.dataset import load, write_episode

    path = write_fixture(SyntheticConfig(out=str(tmp_path / "d"), episodes=3, steps=60, height=H, width=W))
    first = OfflineData(path, (20, 30), seed=0)
    caches = sorted((tmp_path / "d" / ".cache" / "frames_20x30").glob("*.npy"))
    assert len(caches) == 3
    again = OfflineData(path, (20, 30), seed=0)
    for a, b in zip(first.episodes, again.episodes):
        assert torch.equal(a.frames, b.frames)
    ds = load(path)  # rewrite episode 0 with other images: its cache entry must not be used
    ep = ds[0]
    steps = {k: ep[k] for k in ep.keys()}
    steps["image"] = 255 - steps["image"]
    write_episode(path, 0, steps, ep.attrs)
    fresh = OfflineData(path, (20, 30), seed=0)
    assert not torch.equal(fresh.episodes[0].frames, first.episodes[0].frames)
    assert torch.equal(fresh.episodes[1].frames, first.episodes[1].frames)


def test_the_synthetic_fixture_steers_like_the_env_positive_left():
    """The fixture shares the product's facts: a left turn is a positive steer and a rising yaw, as in
    the env; the car's steering limit and wheelbase; the paper's weathers."""
    from agents.data.synthetic import MAX_STEER_RAD, WEATHERS, WHEELBASE, SyntheticConfig, simulate_episode
    from vtg_gym.vehicles.spec import CAR
    from vtg_gym.weather.presets import PAPER_WEATHERS

    assert (WHEELBASE, MAX_STEER_RAD, WEATHERS) == (CAR.wheelbase_m, CAR.max_steer_rad, tuple(PAPER_WEATHERS))
    left = right = 0
    for episode in range(4):
        steps, _ = simulate_episode(SyntheticConfig(out="unused", steps=400, noise=False), episode)
        turn_rate = np.gradient(np.unwrap(steps["yaw"]))
        for command, sign in ((0, 1.0), (1, -1.0)):  # 0 turn left, 1 turn right (the env's order)
            rows = (steps["command"] == command) & (np.abs(turn_rate) > 0.01)
            if rows.sum() > 10:
                assert np.mean(np.sign(steps["expert_action"][rows, 0]) == sign) > 0.8
                assert np.mean(np.sign(turn_rate[rows]) == sign) > 0.8
                left += command == 0
                right += command == 1
    assert left and right  # both kinds of turn were seen
