import numpy as np
import pytest
import torch

from agents.data.offline import OfflineData
from agents.data.windows import episode_windows
from agents.driving import MotionHistory, RollingFeatureBuffer, TrajectoryPlanner
from agents.vtgnet import VTGNet
from agents_helpers import H, W, fixture_dataset, single_thread, tiny_vtgnet_config  # noqa: F401

pytestmark = pytest.mark.usefixtures("single_thread")


def test_buffer_runs_the_cnn_once_per_step_and_matches_recomputation():
    torch.manual_seed(0)
    calls = []

    def encode(branch, frames):
        calls.append((branch, frames.shape[0]))
        return frames.float().mean(dim=(1, 2, 3))[:, None] + branch   # a stand-in feature

    buf = RollingFeatureBuffer(encode)
    frames = [torch.full((3, 4, 4), float(i), dtype=torch.float32) for i in range(60)]
    for t, f in enumerate(frames):
        buf.push(f)
        window = buf.window(2)
        ids = [max(t + o, 0) for o in range(-22, 1, 2)]
        assert torch.equal(window[:, 0], torch.tensor([float(i) + 2 for i in ids]))
    # Steady command: one frame per step (plus the two warm-up steps where the window is short).
    assert sum(n for _, n in calls) == 60 and all(n == 1 for _, n in calls)
    assert len(buf.frames) == 23 and len(buf.features[2]) <= 23
    calls.clear()
    buf.push(torch.zeros(3, 4, 4))
    buf.window(0)                                 # a command switch: the new branch fills its window once
    assert calls == [(0, 12)]
    buf.push(torch.zeros(3, 4, 4))
    buf.window(0)
    assert calls[-1] == (0, 12)                   # the other parity's 11 and the newest frame, once
    buf.push(torch.zeros(3, 4, 4))
    buf.window(0)
    assert calls[-1] == (0, 1)


def test_motion_history_matches_training_windows():
    path = fixture_dataset()
    from vtg_gym.dataset import load

    ep = load(path)[0]
    w = episode_windows(ep["position"], ep["yaw"], ep["speed"], ep["noise"])
    hist = MotionHistory()
    for t in range(60):
        hist.push(ep["position"][t, 0], ep["position"][t, 1], ep["yaw"][t], ep["speed"][t])
        if w.in_range[t]:  # every step, the first 22 (whose past is clamped to step 0) included
            assert np.allclose(hist.window(), w.motions[t], atol=1e-4), t
    assert w.in_range[:60].all()


def test_planner_equals_the_model_on_the_same_window():
    torch.manual_seed(0)
    model = VTGNet(tiny_vtgnet_config()).eval()
    data = OfflineData(fixture_dataset(), (H, W), seed=0)
    ep = data.episodes[0]
    from vtg_gym.dataset import load

    raw = load(fixture_dataset())[0]
    planner = TrajectoryPlanner(model)
    t_end = 50
    for t in range(t_end + 1):
        out = planner.step(raw["image"][t], *raw["position"][t, :2], raw["yaw"][t], raw["speed"][t], 2)
    idx = torch.arange(t_end - 22, t_end + 1, 2)
    ref = model(ep.frames[idx][None], torch.from_numpy(ep.windows.motions[t_end])[None], torch.tensor([2]))
    assert torch.allclose(out.trajectory, ref.trajectory, atol=1e-5)
    assert torch.allclose(out.attention, ref.attention, atol=1e-6)
    assert planner.features.encoded_frames == t_end + 1


def test_straight_history_plans_from_the_frames_and_the_speed_alone():
    """With straight_history the planner sees straight driving at the current speed, whatever the
    vehicle really did: two drives with the same frames and final speed but different paths plan alike;
    without it they differ."""
    torch.manual_seed(0)
    model = VTGNet(tiny_vtgnet_config()).eval()
    from vtg_gym.dataset import load

    raw = load(fixture_dataset())[0]
    plans = {}
    for straight in (False, True):
        for wiggle in (0.0, 0.8):
            planner = TrajectoryPlanner(model, straight_history=straight)
            for t in range(31):
                x, y = raw["position"][t, :2]
                out = planner.step(raw["image"][t], x, y + wiggle * np.sin(t / 3.0), raw["yaw"][t], raw["speed"][t], 2)
            plans[straight, wiggle] = out.trajectory
    assert torch.allclose(plans[True, 0.0], plans[True, 0.8])
    assert not torch.allclose(plans[False, 0.0], plans[False, 0.8], atol=1e-4)


def test_current_frame_only_plans_from_the_latest_frame_alone():
    """With current_frame_only (and straight_history) two drives that end on the same frame and speed
    plan alike, whatever frames came before; without it the earlier frames change the plan."""
    torch.manual_seed(0)
    model = VTGNet(tiny_vtgnet_config(attention_gain=12.0)).eval()
    # an untrained trunk maps every image to nearly the same features: use the images' channel means
    model.encode = lambda branch, frames: frames.float().mean(dim=(2, 3)).repeat(1, 8) / 255.0
    from vtg_gym.dataset import load

    raw = load(fixture_dataset())[0]
    rng = np.random.default_rng(0)
    last = raw["image"][70]
    histories = {"still": [last] * 23, "noise": [rng.integers(0, 256, last.shape, np.uint8) for _ in range(22)] + [last]}
    plans = {}
    for only in (False, True):
        for name, frames in histories.items():
            planner = TrajectoryPlanner(model, straight_history=True, current_frame_only=only)
            for t, image in enumerate(frames):
                out = planner.step(image, *raw["position"][t, :2], raw["yaw"][t], raw["speed"][70], 2)
            plans[only, name] = out.trajectory
    assert torch.equal(plans[True, "still"], plans[True, "noise"])
    assert (plans[False, "still"] - plans[False, "noise"]).abs().max() > 1e-4


def test_a_frame_model_refuses_the_history_options_it_cannot_apply():
    """straight_history, current_frame_only and fused change a window's history or forward; a
    single-frame model has none, so asking for them is an error, not an ablation silently not run."""
    from agents.driving.planner import FramePlannerDriver, planner_for
    from agents.registry import get

    model = get("frame_planner").make()
    assert isinstance(planner_for(model, "frame"), FramePlannerDriver)
    for option in ("straight_history", "current_frame_only", "fused"):
        with pytest.raises(ValueError, match=f"{option} apply to windowed models"):
            planner_for(model, "frame", **{option: True})
    with pytest.raises(ValueError, match="is not a trajectory model"):
        planner_for(model, "control")
