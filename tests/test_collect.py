"""python -m vtg_gym.collect: the recorded data, noise exactness, recovery, determinism, resume, interrupts."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from vtg_gym.collect.cli import main
from vtg_gym.collect.plan import CollectConfig
from vtg_gym.collect.recovery import dataset_recovery
from vtg_gym.collect.run import CollectError, collect
from vtg_gym.dataset import OUTCOMES, episode_ids, load

REPO = Path(__file__).resolve().parents[1]
SMALL = dict(towns=("Town01",), vehicles=("car",), traffic=("empty",), weathers=("clear_day", "rainy_sunset"),
             episodes_per_weather=1, resolution=(24, 48), route_length_m=(130.0, 200.0))
SMALL_ARGS = ["--traffic", "empty", "--weathers", "clear_day,rainy_sunset", "--resolution", "24x48",
              "--route-length", "130", "200", "--quiet"]


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    out = tmp_path_factory.mktemp("small")
    result = collect(out, CollectConfig(**SMALL), workers=1, progress=False)
    assert result.episodes_run == 2
    return out


def test_recorded_fields_and_attributes(small):
    ds = load(small)
    assert len(ds) == 2
    for ep, weather in zip(ds, ("clear_day", "rainy_sunset")):
        assert ep["expert_plan"].shape == (len(ep), 22, 3) and np.all(ep["driver"] == 0)
        a = ep.attrs
        assert (a["town"], a["vehicle"], a["traffic"], a["weather"], a["noise"]) == ("Town01", "car", "empty", weather, True)
        assert a["outcome"] == "success" and a["steps"] == len(ep) and a["noise_events"] >= 1
        # AddNoise while collecting: a perturbation every 6 s (90 steps at 15 Hz), the first at 6 s.
        onsets = np.flatnonzero(np.diff(np.concatenate([[0], np.asarray(ep["noise"]).astype(int)])) == 1)
        assert a["noise_period_s"] == 6.0 and list(onsets) == [90 * (k + 1) for k in range(len(onsets))], onsets
        assert ep["image"].shape == (len(ep), 24, 48, 3) and ep["image"].std() > 5  # rendered, not blank
        assert ep.final["image"].shape == (24, 48, 3)
        assert np.all(np.diff(ep["time"]) > 0) and np.all(ep["collision"] == 0)
        # the pose moves consistently with the recorded speed
        step = np.linalg.norm(np.diff(ep["position"][:, :2], axis=0), axis=1)
        np.testing.assert_allclose(step, ep["speed"][1:] * a["dt"], atol=0.15)
        assert 0.0 <= ep["route_completion"].min() and ep["route_completion"].max() <= 1.0
        assert set(np.unique(ep["command"])) <= {0, 1, 2}
        # the env's odometry: the start pose's frame, so its distance from the start is the world one
        odo = ep["odometry"]
        assert odo.shape == (len(ep), 3) and ep.final["odometry"].shape == (3,)
        np.testing.assert_allclose(odo[0], 0.0, atol=0.05)
        world = np.linalg.norm(ep["position"][:, :2] - ep["position"][0, :2], axis=1)
        np.testing.assert_allclose(np.linalg.norm(odo[:, :2], axis=1), world, atol=0.1)


def test_applied_steering_differs_exactly_in_noise_and_recovers(small):
    stats = dataset_recovery(load(small))
    s = stats["steering"]
    assert s["noise_steps"] > 0
    assert s["noise_steps_differing"] + s["clipped_in_noise"] == s["noise_steps"]
    assert s["clean_steps_differing"] == 0 and s["throttle_brake_differing"] == 0
    assert stats["perturbations"] >= 2
    assert stats["recovered_fraction"] == 1.0, stats["not_recovered"]
    assert stats["recovery_time_s"]["max"] <= 3.0


def test_same_seed_same_dataset_with_any_workers(small, tmp_path):
    collect(tmp_path, CollectConfig(**SMALL), workers=2, progress=False)
    a, b = load(small), load(tmp_path)
    assert a.episode_ids == b.episode_ids
    for ea, eb in zip(a, b):
        for name in ea.keys():
            np.testing.assert_array_equal(ea[name], eb[name], err_msg=name)
    other = collect(tmp_path / "s1", CollectConfig(**dict(SMALL, seed=1)), workers=1, progress=False)
    assert other.episodes_run == 2
    assert load(tmp_path / "s1")[0].attrs["seed"] != a[0].attrs["seed"]


def test_resume_rules(small, tmp_path, capsys):
    with pytest.raises(CollectError, match="--resume"):
        collect(small, CollectConfig(**SMALL), workers=1, progress=False)
    again = collect(small, CollectConfig(**SMALL), workers=1, resume=True, progress=False)
    assert again.episodes_run == 0 and again.episodes_total == 2
    with pytest.raises(CollectError, match="other options"):
        collect(small, CollectConfig(**dict(SMALL, seed=5)), workers=1, resume=True, progress=False)


@pytest.mark.parametrize("argv, fragment", [
    (["--towns", "Town9"], "Town01"),
    (["--vehicles", "bus"], "motorcycle"),
    (["--weathers", "snow"], "clear_day"),
    (["--traffic", "jam"], "empty"),
    (["--agent", "nobody"], "registered agents"),
    (["--weathers", "all,clear_day"], "'all' stands alone"),
    (["--noise-period", "nan"], "--noise-period must be a finite number"),
    (["--route-length", "200", "inf"], "--route-length MAX must be a finite number"),
    # an option that only acts with another is an error without it, not silently ignored
    (["--record-max", "5"], "no effect without --record"),
    (["--minari-overwrite"], "no effect without --minari-id"),
    (["--takeover-offset", "1.0"], "DAgger options"),
    (["--takeover-hold", "2"], "DAgger options"),
])
def test_bad_options_name_valid_choices(argv, fragment, tmp_path, capsys):
    traffic = [] if "--traffic" in argv else ["--traffic", "empty"]
    assert main(["--out", str(tmp_path)] + traffic + argv) == 2
    assert fragment in capsys.readouterr().err


def test_help_documents_every_option(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    text = capsys.readouterr().out
    for flag in ("--out", "--episodes-per-weather", "--towns", "--vehicles", "--traffic", "--weathers", "--noise",
                 "--no-noise", "--resolution", "--workers", "--seed", "--resume", "--minari-id", "--agent-kwargs",
                 "--labeller", "--takeover-offset", "--takeover-hold"):
        assert flag in text


def _start(out, *extra):
    cmd = [sys.executable, "-m", "vtg_gym.collect", "--out", str(out), "--episodes-per-weather", "3",
           "--workers", "2"] + SMALL_ARGS + list(extra)
    return subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)


def _wait_for(out, n, proc, timeout=600):
    """Until ``out`` holds ``n`` episodes (the timeout only bounds a hang: a loaded machine is slow)."""
    t0 = time.time()
    while len(episode_ids(out)) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.time() - t0 < timeout, f"fewer than {n} episodes after {timeout} s"
        time.sleep(0.2)


def _wait_until_group_gone(pgid, timeout=120):
    """Until no process of group ``pgid`` (the collector's session: it and its workers) is left."""
    t0 = time.time()
    while True:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return
        assert time.time() - t0 < timeout, "the collector's workers outlived it"
        time.sleep(0.1)


@pytest.mark.slow
def test_sigint_then_sigkill_then_resume_loses_nothing(tmp_path):
    out = tmp_path / "ds"
    proc = _start(out)
    _wait_for(out, 1, proc)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=180)
    assert proc.returncode == 130, err.decode()
    n_int = len(episode_ids(out))
    assert 1 <= n_int < 6 and len(load(out)) == n_int

    proc = _start(out, "--resume")
    _wait_for(out, n_int + 1, proc)
    os.kill(proc.pid, signal.SIGKILL)  # the collector itself; its workers die with it
    proc.wait(timeout=30)
    n_kill = len(episode_ids(out))
    _wait_until_group_gone(proc.pid)  # the workers die with it (they are in its session)...
    assert len(episode_ids(out)) == n_kill  # ...and none wrote an episode on the way out
    load(out)  # loads, whatever was in flight

    proc = _start(out, "--resume")
    stdout, err = proc.communicate(timeout=180)
    assert proc.returncode == 0, err.decode()
    assert b"6/6 episodes" in stdout
    ds = load(out)
    assert ds.episode_ids == list(range(6))
    plan = CollectConfig(**dict(SMALL, weathers=("clear_day", "rainy_sunset"), episodes_per_weather=3)).episodes()
    seeds = set()
    for ep, spec in zip(ds, plan):
        a = ep.attrs
        assert (a["seed"], a["weather"]) == (spec.seed, spec.weather)
        assert len(ep) == a["steps"] and a["outcome"] in OUTCOMES  # whole episodes, driven to their end
        assert a["outcome"] == "success" and ep["route_completion"][-1] > 0.9
        seeds.add(a["seed"])
    assert len(seeds) == 6  # no episode twice
    assert not list((out / "episodes").glob(".*.tmp"))
