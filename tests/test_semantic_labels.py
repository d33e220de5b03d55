"""Semantic labels, the simulator's free auxiliary targets: the env's ``info["semantic"]``, the
collector's ``--semantic`` field, and what they mark (a walker placed in the lane is labelled a
pedestrian where its pixels are)."""

import json

import gymnasium as gym
import numpy as np
import pytest

import vtg_gym  # noqa: F401  (registers the envs)
from experiments.pedestrian_pixels import Scene
from vtg_gym.collect.plan import CollectConfig
from vtg_gym.collect.run import collect
from vtg_gym.dataset import load
from vtg_gym.render.labels import OBJECT, PEDESTRIAN, ROAD, SEMANTIC_CLASSES, SKY, VEHICLE, semantic_labels


def test_a_walker_in_the_lane_is_labelled_pedestrian_where_its_pixels_are():
    scene = Scene(seed=0)
    try:
        world = scene.base.world
        classes = world.traffic.body_classes

        def labelled():
            frame, pose = scene.frame()
            with_bodies = world.render_frame(world.camera, world.ground, pose,
                                             scene.base.weather.preset.lighting, bodies=True)
            np.testing.assert_array_equal(with_bodies.rgb, frame.rgb)  # asking for bodies changes no pixel
            return frame, semantic_labels(with_bodies, classes)

        scene.place(None)
        empty, empty_labels = labelled()
        scene.place(10.0)
        full, full_labels = labelled()
    finally:
        scene.close()
    person = np.abs(full.depth_m - empty.depth_m) > 0.05           # the pixels the walker covers
    new_pedestrian = (full_labels == PEDESTRIAN) & (empty_labels != PEDESTRIAN)
    assert person.sum() > 40  # about 65 px at 10 m (experiments/pedestrian_pixels.py)
    iou = (person & new_pedestrian).sum() / (person | new_pedestrian).sum()
    assert iou > 0.9, iou
    # elsewhere the labels are the surface classes: road below the horizon, sky above it
    assert (full_labels[~person] == empty_labels[~person]).mean() > 0.99
    assert (empty_labels == ROAD).mean() > 0.1 and (empty_labels == SKY).mean() > 0.05


def test_env_info_carries_the_labels_of_the_observed_image():
    kw = dict(traffic="dynamic", town="Town01", vehicle="car", camera={"height": 44, "width": 100})
    plain, labelled = gym.make("vtg_gym/Drive-v0", **kw), gym.make("vtg_gym/Drive-v0", semantic_labels=True, **kw)
    try:
        a, _ = plain.reset(seed=3)
        b, info = labelled.reset(seed=3)
        seen = set()
        for _ in range(30):
            np.testing.assert_array_equal(a["image"], b["image"])  # the same frames with and without labels
            sem = info["semantic"]
            assert sem.shape == (44, 100) and sem.dtype == np.uint8 and int(sem.max()) < len(SEMANTIC_CLASSES)
            seen |= set(np.unique(sem).tolist())
            a, *_ = plain.step([0.0, 0.5, 0.0])
            b, _, _, _, info = labelled.step([0.0, 0.5, 0.0])
        assert {ROAD, SKY, OBJECT} <= seen and seen & {VEHICLE, PEDESTRIAN}, seen
        assert "semantic" not in plain.reset(seed=3)[1]
    finally:
        plain.close()
        labelled.close()
    with pytest.raises(ValueError, match="semantic_labels"):
        gym.make("vtg_gym/Drive-v0", semantic_labels=True, camera_enabled=False)


def test_collector_records_labels_and_resumes_runs_written_before_the_option(tmp_path):
    cfg = CollectConfig(traffic=("dynamic",), weathers=("clear_day",), episodes_per_weather=1, resolution=(24, 48),
                        route_length_m=(60.0, 80.0), semantic=True)
    collect(tmp_path, cfg, workers=1, progress=False)
    ep = load(tmp_path)[0]
    assert ep["semantic"].shape == (len(ep), 24, 48) and ep["semantic"].dtype == np.uint8
    assert int(ep["semantic"].max()) < len(SEMANTIC_CLASSES) and (ep["semantic"] == ROAD).mean() > 0.1

    plain = tmp_path / "plain"
    off = CollectConfig(traffic=("empty",), weathers=("clear_day",), episodes_per_weather=1, resolution=(24, 48),
                        route_length_m=(60.0, 80.0))
    collect(plain, off, workers=1, progress=False)
    assert "semantic" not in load(plain)[0].keys()
    meta_file = plain / "dataset.json"
    meta = json.loads(meta_file.read_text())
    del meta["meta"]["collect"]["semantic"]  # a run recorded before the option existed
    meta_file.write_text(json.dumps(meta))
    assert collect(plain, off, workers=1, resume=True, progress=False).episodes_run == 0
