"""AddNoise: the schedule, the triangle, seeding, the info keys, and that it reaches the vehicle."""

from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest

from vtg_gym.wrappers import AddNoise, NoiseConfig


class RecordingEnv(gym.Env):
    """A stand-in env that records the actions it is given (15 Hz like Drive-v0)."""

    observation_space = gym.spaces.Box(-1, 1, (1,), np.float32)
    action_space = gym.spaces.Box(np.array([-1, 0, 0], np.float32), np.array([1, 1, 1], np.float32))

    def __init__(self):
        self.config = SimpleNamespace(dt=1 / 15)
        self.actions = []

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.actions = []
        return np.zeros(1, np.float32), {}

    def step(self, action):
        self.actions.append(np.array(action))
        return np.zeros(1, np.float32), 0.0, False, False, {"action_applied": np.array(action)}


def run(env, steps, seed, steer=0.1):
    env.reset(seed=seed)
    infos = [env.step(np.array([steer, 0.4, 0.0], np.float32))[4] for _ in range(steps)]
    return infos


def test_schedule_shape_and_info():
    env = AddNoise(RecordingEnv(), NoiseConfig(period_s=5.0))
    infos = run(env, 15 * 31, seed=3)
    active = np.array([i["noise_active"] for i in infos])
    noise = np.array([i["noise_steer"] for i in infos])
    applied = np.array([i["steer_applied"] for i in infos])
    runs = np.flatnonzero(np.diff(np.concatenate([[0], active.astype(int), [0]])) == 1)
    assert list(runs) == [75 * k for k in range(1, 7)]  # one perturbation every 5 s (75 steps), first at 5 s
    assert len(env.events) == 6
    for ev in env.events:
        assert 3 <= ev.steps <= 15  # 0.2 .. 1.0 s at 15 Hz
        assert 0.15 <= abs(ev.peak) <= 0.5
        vals = noise[ev.start:ev.start + ev.steps]
        assert np.all(np.sign(vals) == np.sign(ev.peak)) and np.all(vals != 0)
        peak_at = int(np.argmax(np.abs(vals)))
        assert abs(peak_at - (ev.steps - 1) / 2) <= 0.5  # triangle: peak in the middle
        assert np.all(np.diff(np.abs(vals[:peak_at + 1])) > 0) and np.all(np.diff(np.abs(vals[peak_at:])) < 0)
    assert np.all(noise[~active] == 0)
    np.testing.assert_allclose(applied, np.clip(0.1 + noise, -1, 1), atol=1e-6)
    sent = np.array(env.unwrapped.actions)
    np.testing.assert_allclose(sent[:, 0], applied, atol=1e-7)
    assert np.all(sent[:, 1] == np.float32(0.4)) and np.all(sent[:, 2] == 0)  # throttle, brake untouched
    assert all(i["steer_intended"] == pytest.approx(0.1) for i in infos)


def test_signs_and_sizes_vary():
    env = AddNoise(RecordingEnv(), period_s=2.0)
    run(env, 15 * 200, seed=0)
    peaks = np.array([e.peak for e in env.events])
    durations = np.array([e.steps for e in env.events])
    assert len(peaks) == 99
    assert 0.35 < np.mean(peaks > 0) < 0.65
    assert np.abs(peaks).min() < 0.2 and np.abs(peaks).max() > 0.45
    assert durations.min() == 3 and durations.max() == 15


def test_same_seed_same_noise_other_seed_other_noise():
    a = AddNoise(RecordingEnv(), period_s=5.0)
    b = AddNoise(RecordingEnv(), period_s=5.0)
    run(a, 400, seed=11)
    run(b, 400, seed=11)
    assert a.events == b.events
    run(b, 400, seed=12)
    assert a.events != b.events
    first = list(a.events)
    run(a, 400, seed=12)
    run(a, 400, seed=11)  # reusing the wrapper: the seed alone decides
    assert a.events == first


def test_box_shape_clipping_and_disabled():
    env = AddNoise(RecordingEnv(), period_s=2.0, shape="box", min_magnitude=0.5, max_magnitude=0.5)
    infos = run(env, 100, seed=0, steer=0.9)
    on = [i for i in infos if i["noise_active"]]
    assert on and all(abs(i["noise_steer"]) == 0.5 for i in on)
    assert all(-1.0 <= i["steer_applied"] <= 1.0 for i in infos)
    off = AddNoise(RecordingEnv(), period_s=2.0, enabled=False)
    infos = run(off, 100, seed=0)
    assert not any(i["noise_active"] for i in infos) and all(i["steer_applied"] == pytest.approx(0.1) for i in infos)


@pytest.mark.parametrize("kwargs, fragment", [
    (dict(period_s=0.5), "shorter than period_s"),
    (dict(min_duration_s=0.0), "durations"),
    (dict(min_magnitude=0.6, max_magnitude=0.5), "magnitudes"),
    (dict(shape="sine"), "triangle"),
    (dict(period_s=float("nan")), "period_s must be a finite number"),  # NaN passes a plain `<= 0` check
    (dict(period_s=float("inf")), "period_s must be a finite number"),
    (dict(first_onset_s=float("nan")), "first_onset_s must be a finite number"),
])
def test_bad_noise_config_is_a_clear_error(kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        NoiseConfig(**kwargs)
    with pytest.raises(ValueError, match="unknown key"):
        AddNoise(RecordingEnv(), periode=5.0)


def test_noise_reaches_the_vehicle():
    import vtg_gym  # noqa: F401

    env = AddNoise(gym.make("vtg_gym/Drive-v0", camera_enabled=False, route_length_m=(150.0, 250.0)),
                   period_s=2.0, min_magnitude=0.4, max_magnitude=0.4, shape="box")
    try:
        env.reset(seed=5)
        yaw_rates = []
        for _ in range(60):
            _, _, term, trunc, info = env.step(np.array([0.0, 0.5, 0.0], np.float32))
            np.testing.assert_allclose(info["action_applied"][0], info["steer_applied"], atol=1e-7)
            yaw_rates.append((info["noise_active"], env.unwrapped.privileged().ego.yaw_rate))
            assert not (term or trunc)
        turning = [abs(r) for a, r in yaw_rates[33:45] if a]
        assert max(turning) > 0.2  # the perturbation turns the vehicle
        assert max(abs(r) for a, r in yaw_rates[:29]) < 0.05  # nothing before the first perturbation
    finally:
        env.close()


def test_unseeded_reset_draws_new_noise_from_the_first_seed():
    a = AddNoise(RecordingEnv(), period_s=2.0)
    b = AddNoise(RecordingEnv(), period_s=2.0)
    episodes = []
    for env in (a, b):
        run(env, 200, seed=5)
        eps = [list(env.events)]
        for _ in range(2):
            env.reset()  # no seed: the stream goes on
            for _ in range(200):
                env.step(np.array([0.1, 0.4, 0.0], np.float32))
            eps.append(list(env.events))
        episodes.append(eps)
    assert episodes[0] == episodes[1]  # the same first seed, the same later episodes
    first, second, third = episodes[0]
    assert first != second and second != third and first != third  # each new episode is new noise


def test_action_intended_is_the_whole_action_and_only_the_steering_is_perturbed():
    env = AddNoise(RecordingEnv(), period_s=2.0)
    env.reset(seed=1)
    action = np.array([0.2, 0.6, 0.1], np.float32)
    infos = [env.step(action)[4] for _ in range(120)]
    on = [i for i in infos if i["noise_active"]]
    assert on and len(on) < len(infos)
    for i in infos:
        np.testing.assert_array_equal(i["action_intended"], action)
        sent = i["action_applied"]
        assert sent[1] == action[1] and sent[2] == action[2]
        assert (sent[0] != action[0]) == i["noise_active"]


def test_an_env_without_a_control_period_is_refused():
    """AddNoise times its perturbations in seconds by the env's control period; an env without one is
    an error naming what it needs (it was taken as 15 Hz)."""
    class Bare(RecordingEnv):
        def __init__(self):
            super().__init__()
            del self.config

    with pytest.raises(TypeError, match=r"env.unwrapped.config.dt .* Bare has none"):
        AddNoise(Bare(), period_s=2.0)
