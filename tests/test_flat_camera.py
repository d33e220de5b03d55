"""FlatCamera: the camera Dict as one float32 vector with a fixed layout, and the SB3 extractor that
undoes it inside the network."""

import gymnasium as gym
import numpy as np
import pytest

import vtg_gym  # noqa: F401  (registers the envs)
from vtg_gym.wrappers.flat_camera import FlatCamera, FlatCameraLayout, flatten


def _obs(rng, n=None, h=4, w=5):
    lead = () if n is None else (n,)
    return {"image": rng.integers(0, 256, lead + (h, w, 3), dtype=np.uint8),
            "speed": rng.uniform(-1, 12, lead + (1,)).astype(np.float32),
            "command": rng.integers(0, 3, lead) if n is not None else int(rng.integers(0, 3)),
            "odometry": rng.uniform(-9, 9, lead + (3,)).astype(np.float32)}


def test_the_layout_puts_image_speed_and_command_where_it_says():
    rng = np.random.default_rng(0)
    layout = FlatCameraLayout(4, 5)
    obs = _obs(rng)
    v = flatten(obs, layout)
    assert v.shape == (4 * 5 * 3 + 1 + 3,) == (layout.size,) and v.dtype == np.float32
    np.testing.assert_array_equal(v[layout.image].reshape(4, 5, 3), obs["image"])
    assert v[layout.speed] == obs["speed"][0]
    np.testing.assert_array_equal(v[layout.command], np.eye(3)[obs["command"]])
    assert layout.space().contains(v)
    batch = _obs(rng, n=6)
    vb = flatten(batch, layout)
    assert vb.shape == (6, layout.size)
    np.testing.assert_array_equal(vb[2], flatten({k: x[2] for k, x in batch.items()}, layout))


def test_bad_observations_are_refused():
    rng = np.random.default_rng(1)
    with pytest.raises(ValueError, match="the layout's"):
        flatten(_obs(rng, h=6), FlatCameraLayout(4, 5))
    with pytest.raises(ValueError, match="command must be in 0..2"):
        flatten({**_obs(rng), "command": 3}, FlatCameraLayout(4, 5))
    with pytest.raises(ValueError, match="a Dict with image, speed and command"):
        FlatCameraLayout.of(gym.spaces.Box(0, 1, (22,), np.float32))
    with pytest.raises(ValueError, match="positive image size"):
        FlatCameraLayout(0, 5)


def test_the_wrapped_env_passes_gymnasiums_check_and_flattens_what_the_env_renders():
    from gymnasium.utils.env_checker import check_env

    def make():
        return gym.make("vtg_gym/Drive-v0", observation="camera", camera={"height": 36, "width": 48},
                        route_length_m=(60.0, 100.0))

    env, plain = FlatCamera(make()), make()
    try:
        check_env(env, skip_render_check=True)
        assert env.observation_space == FlatCameraLayout(36, 48).space()
        v, _ = env.reset(seed=3)
        d, _ = plain.reset(seed=3)
        np.testing.assert_array_equal(v, flatten(d, env.layout))
        assert v[env.layout.image].std() > 1, "the camera was rendered"
    finally:
        env.close()
        plain.close()


def test_the_extractor_is_the_cnn_of_the_image_beside_speed_and_command():
    import torch as th

    from agents.rl.flat_camera import FlatCameraExtractor

    layout = FlatCameraLayout(36, 40)
    ex = FlatCameraExtractor(layout.space(), 36, 40, cnn_dim=16)
    assert ex.flat_camera == (36, 40) and ex.features_dim == 16 + 4
    batch = _obs(np.random.default_rng(2), n=3, h=36, w=40)
    with th.no_grad():
        got = ex(th.as_tensor(flatten(batch, layout)))
        image = th.as_tensor(batch["image"]).permute(0, 3, 1, 2).float() / 255.0
        want = th.cat([ex.cnn(image), th.as_tensor(flatten(batch, layout)[:, layout.image_size:])], dim=1)
    th.testing.assert_close(got, want)
    with pytest.raises(ValueError, match="at least 36 px"):
        FlatCameraExtractor(FlatCameraLayout(24, 40).space(), 24, 40)
    with pytest.raises(ValueError, match="36x30 image has 3244 values"):
        FlatCameraExtractor(FlatCameraLayout(36, 40).space(), 36, 30)
