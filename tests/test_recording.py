"""Videos: ``--record`` on the benchmark (MP4 next to the episode JSON, results unchanged), the
overlays' projection, and gymnasium's RecordVideo on a vtg_gym env."""

import csv
import json
import os

import gymnasium as gym
import numpy as np
import pytest

import vtg_gym  # noqa: F401
from vtg_gym.jobs.recording import RecordConfig
from vtg_gym.benchmark.runner import BenchmarkConfig, run_benchmark

from vtg_gym.render.video import Mp4Writer, read_mp4

SHORT = (60.0, 80.0)


def _rows(d):
    with open(d / "episodes.csv") as f:
        return [{k: v for k, v in r.items() if k not in ("wall_s", "video")} for r in csv.DictReader(f)]


def test_mp4_writer_round_trip_and_bad_frames(tmp_path):
    path = tmp_path / "v.mp4"
    with Mp4Writer(path, 15) as w:
        for i in range(12):
            w.write(np.full((40, 64, 3), i * 20, np.uint8))
        with pytest.raises(ValueError, match="differs from the video's"):
            w.write(np.zeros((30, 64, 3), np.uint8))
        with pytest.raises(ValueError, match="HxWx3 uint8"):
            w.write(np.zeros((40, 64), np.uint8))
    assert read_mp4(path) == (12, (64, 40))
    with Mp4Writer(tmp_path / "odd.mp4", 15) as w:
        w.write(np.zeros((9, 15, 3), np.uint8))
    assert read_mp4(tmp_path / "odd.mp4") == (1, (16, 10))  # padded to even sizes
    (tmp_path / "odd.mp4").unlink()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # the temporary file became v.mp4
    w = Mp4Writer(tmp_path / "dropped.mp4", 15)
    w.write(np.zeros((8, 8, 3), np.uint8))
    assert w.close(keep=False) is None and list(tmp_path.iterdir()) == [path]


def test_recording_all_writes_decodable_videos_and_changes_no_result(tmp_path):
    cfg = BenchmarkConfig(agent="expert", tasks=("NewVehicle-Empty",), episodes_per_task=2, route_length_m=SHORT)
    plain = run_benchmark(tmp_path / "plain", cfg, progress=False)
    recorded = run_benchmark(tmp_path / "rec", cfg, progress=False, record=RecordConfig("all"))
    assert plain["results"] == recorded["results"]
    assert _rows(tmp_path / "plain") == _rows(tmp_path / "rec")
    for doc in (json.loads(p.read_text()) for p in sorted((tmp_path / "rec" / "episodes").rglob("ep_*.json"))):
        frames, size = read_mp4(tmp_path / "rec" / doc["video"])
        assert frames == doc["steps"] + 1 and size == (320, 240)  # the reset, then every step; the chase view
    assert not list((tmp_path / "plain").rglob("*.mp4"))


def test_failures_only_with_the_camera_beside_the_chase_view_and_a_limit(tmp_path):
    cfg = BenchmarkConfig(agent="file_agents:look_and_steer_left", tasks=("TrainingConditions-Empty",),
                          episodes_per_task=2, route_length_m=SHORT)
    out = tmp_path / "fail"
    run_benchmark(out, cfg, progress=False, record=RecordConfig("failures", max_videos=1))
    docs = [json.loads(p.read_text()) for p in sorted((out / "episodes").rglob("ep_*.json"))]
    assert [d["outcome"] for d in docs] != ["success", "success"]
    videos = sorted(out.rglob("*.mp4"))
    assert len(videos) == 1 and docs[0]["video"] == str(videos[0].relative_to(out)) and "video" not in docs[1]
    frames, (w, h) = read_mp4(videos[0])
    assert frames == docs[0]["steps"] + 1 and h == 240 and w == 320 + 2 * round(200 * 240 / 88 / 2)  # camera + chase
    expert = BenchmarkConfig(agent="expert", tasks=("NewVehicle-Empty",), episodes_per_task=1, route_length_m=SHORT)
    run_benchmark(tmp_path / "ok", expert, progress=False, record=RecordConfig("failures"))
    assert not list((tmp_path / "ok").rglob("*.mp4"))  # a success keeps no video
    with pytest.raises(ValueError, match=r"unknown --record 'some'; valid choices are \['none', 'failures', 'all'\]"):
        RecordConfig("some")


def test_the_route_ahead_projects_onto_the_road_in_front_of_the_chase_camera():
    from vtg_gym.envs.drive_env import CHASE_CAMERA
    from vtg_gym.render.overlay import project_world

    env = gym.make("vtg_gym/Drive-v0", render_mode="rgb_array", camera_enabled=False)
    env.reset(seed=0)
    base = env.unwrapped
    state = base.world.ego_state()
    fwd = np.array([np.cos(state.yaw), np.sin(state.yaw), 0.0])
    look_at = state.position + 6.0 * fwd  # where the chase camera looks
    far, behind = state.position + 15.0 * fwd, state.position - 15.0 * fwd
    far[2] = behind[2] = 0.0
    uv, front = project_world(CHASE_CAMERA, base.chase_pose(), np.stack([look_at, far, behind]))
    assert front[0] and front[1] and not front[2]  # 15 m behind the ego is behind the camera too (9 m back)
    np.testing.assert_allclose(uv[0], [CHASE_CAMERA.width / 2, CHASE_CAMERA.height / 2], atol=1e-6)
    assert abs(uv[1][0] - CHASE_CAMERA.width / 2) < 1e-6 and 0 < uv[1][1] < CHASE_CAMERA.height / 2  # farther: higher
    env.close()


def test_gymnasium_record_video_writes_a_playable_file(tmp_path):
    env = gym.make("vtg_gym/Drive-v0", render_mode="rgb_array", camera_enabled=False, route_length_m=SHORT)
    env = gym.wrappers.RecordVideo(env, str(tmp_path), episode_trigger=lambda e: True, disable_logger=True)
    env.reset(seed=0)
    for _ in range(20):
        env.step(np.array([0.0, 0.5, 0.0], np.float32))
    env.close()
    videos = [f for f in os.listdir(tmp_path) if f.endswith(".mp4")]
    assert len(videos) == 1
    frames, size = read_mp4(tmp_path / videos[0])
    assert frames == 21 and size == (320, 240)


class _StraightPlanner:
    """An agent that plans 20 m straight ahead with a 1 m band, as a trajectory agent reports it."""

    needs_camera = False
    last_plan = np.column_stack([np.zeros(22), np.linspace(1.0, 20.0, 22), np.full(22, 5.0)])
    last_plan_sigma_m = np.full(22, 1.0)


def test_a_trajectory_agents_plan_and_band_are_drawn_ahead_of_the_ego(tmp_path):
    from vtg_gym.jobs.recording import EpisodeRecorder
    from vtg_gym.render.overlay import BAND_RGB, PLAN_RGB

    env = gym.make("vtg_gym/Drive-v0", render_mode="rgb_array", camera_enabled=False, traffic="empty")
    obs, info = env.reset(seed=0)
    rec = EpisodeRecorder(tmp_path / "v.mp4", 15)
    rec.image(env, obs, info, _StraightPlanner())  # the first frame: no pose of a previous act yet
    obs, _, _, _, info = env.step(np.zeros(3, np.float32))
    image = rec.image(env, obs, info, _StraightPlanner())
    def near(rgb):  # anti-aliased lines: within a few levels of the colour
        return np.abs(image.astype(int) - np.array(rgb)).max(axis=2) < 25

    plan, band = near(PLAN_RGB), near(BAND_RGB)
    rows, cols = np.nonzero(plan)
    assert plan.sum() > 50 and band.sum() > 50
    assert abs(np.median(cols) - 160) < 20 and np.median(rows) < 200  # straight ahead, above the ego
    assert rec.image(env, obs, info, None).shape == image.shape  # no agent: no plan, the same frame
    rec.close(keep=False)
    env.close()


def test_collector_records_videos_beside_the_episodes_and_the_data_stay_the_same(tmp_path):
    from vtg_gym.collect.plan import CollectConfig
    from vtg_gym.collect.run import collect
    from vtg_gym.dataset import load

    cfg = CollectConfig(traffic=("empty",), weathers=("clear_day", "rainy_sunset"), episodes_per_weather=1,
                        resolution=(24, 48), route_length_m=SHORT)
    collect(tmp_path / "plain", cfg, workers=1, progress=False)
    collect(tmp_path / "rec", cfg, workers=1, progress=False, record=RecordConfig("all", max_videos=1))
    plain, rec = load(tmp_path / "plain"), load(tmp_path / "rec")
    for a, b in zip(plain, rec):
        assert a.keys() == b.keys()
        for k in a.keys():
            np.testing.assert_array_equal(a[k], b[k])
    videos = sorted((tmp_path / "rec" / "episodes").glob("*.mp4"))
    assert [p.name for p in videos] == ["ep_000000.mp4"]  # --record-max 1: the first by episode id
    frames, size = read_mp4(videos[0])
    assert frames == len(rec[0]) + 1  # the reset, then every step
    assert size == (480 + 320, 240)  # the 24x48 camera scaled to the chase view's 240 px, beside it
    assert len(load(tmp_path / "rec")) == 2  # the videos are not episodes


def test_an_agents_attention_is_drawn_as_a_strip_brightest_where_it_attends():
    from vtg_gym.render.overlay import PLAN_RGB, draw_attention

    image = np.full((240, 320, 3), 100, np.uint8)
    weights = np.full(12, 0.02)
    weights[-1] = 0.78  # the current frame
    draw_attention(image, weights)
    cell, top, left = 12, 240 - 12 - 4, 4
    level = [image[top + cell // 2, left + k * cell + cell // 2].astype(float) for k in range(12)]
    np.testing.assert_allclose(level[-1], PLAN_RGB, atol=1)  # the largest weight: full colour
    assert all(np.all(v < 0.25 * np.asarray(PLAN_RGB) + 2) for v in level[:-1])  # the others dim
    assert image[10, 300].tolist() == [100, 100, 100]  # the rest of the frame untouched
    before = image.copy()
    draw_attention(image, np.full(12, np.nan))  # nothing to show: nothing drawn
    np.testing.assert_array_equal(image, before)
