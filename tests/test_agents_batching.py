import numpy as np
import pytest
import torch

from agents.data.batching import build_trajectory_batch, make_clips, pack_batches
from agents.data.offline import OfflineData
from agents_helpers import fixture_dataset, H, single_thread, W  # noqa: F401

pytestmark = pytest.mark.usefixtures("single_thread")


def _data():
    return OfflineData(fixture_dataset(), (H, W), seed=0)


def test_clips_cover_every_sample_once_per_epoch():
    data = _data()
    eps = data.split("train")
    clips = make_clips(eps, lambda e: e.windows.valid, 6, 2, np.random.default_rng(0))
    seen = {(c.episode, int(t)) for c in clips for t in c.steps}
    assert sum(len(c) for c in clips) == len(seen)
    assert seen == {(e.index, int(t)) for e in eps for t in e.windows.sample_steps}
    for c in clips:
        ep = data.episodes[c.episode]
        assert len(c) <= 6 and (np.diff(c.steps) == 2).all() and (ep.command[c.steps] == c.command).all()


def test_batches_are_single_command_seeded_and_full():
    data = _data()
    eps = data.split("train")

    def plan(seed):
        rng = np.random.default_rng(seed)
        return pack_batches(make_clips(eps, lambda e: e.windows.valid, 6, 2, rng), 10, rng, min_size=2)

    a, b, c = plan(1), plan(1), plan(2)
    key = lambda p: [[(x.episode, x.steps.tolist()) for x in batch] for batch in p]  # noqa: E731
    assert key(a) == key(b) and key(a) != key(c)
    for batch in a:
        assert len({clip.command for clip in batch}) == 1
        assert 2 <= sum(len(clip) for clip in batch) <= 10
    total = sum(len(e.windows.sample_steps) for e in eps)
    assert sum(sum(len(clip) for clip in batch) for batch in a) >= total - 3  # only runts dropped


def test_batch_frames_are_shared_and_windows_are_right():
    data = _data()
    ep = data.split("train")[0]
    steps = ep.windows.sample_steps
    run = steps[:1] + 2 * np.arange(8)
    assert np.isin(run, steps).all()
    clip_cmd = int(ep.command[run[0]])
    from agents.data.batching import Clip

    batch = build_trajectory_batch(data.episodes, [Clip(ep.index, clip_cmd, run)])
    assert batch.frames.shape[0] == 8 + 11               # L + 11 distinct frames instead of 12 L
    windows = batch.window_images()
    assert windows.shape == (8, 12, 3, H, W)
    for b, t in enumerate(run):
        expected = ep.frames[torch.as_tensor(t + np.arange(-22, 1, 2))]
        assert torch.equal(windows[b], expected)
        assert np.allclose(batch.motions[b].numpy(), ep.windows.motions[t])
        assert np.allclose(batch.target[b].numpy(), ep.windows.future[t])
