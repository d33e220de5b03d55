"""The semantic auxiliary target of the frame planner: labels pooled onto the head's grid with road
users kept, class weights, the tapped trunk, and a frame planner that learns the labels beside its plan."""

import json
import shutil

import numpy as np
import pytest
import torch

from agents.data.offline import OfflineData
from agents.data.semantic import NUM_CLASSES, class_weights, pool_semantic, semantic_grid
from agents.nn.mobilenet_v2 import MobileNetV2
from agents.train.checkpoint import load_model
from agents.train.config import TrainConfig
from agents.train.loop import run_training
from agents_helpers import H, W, fixture_dataset, scratch_dir, single_thread, tiny_config  # noqa: F401
from vtg_gym.render.labels import PEDESTRIAN, ROAD, SKY, VEHICLE

pytestmark = pytest.mark.usefixtures("single_thread")


def test_pooling_keeps_a_one_pixel_walker_and_takes_the_majority_elsewhere():
    labels = np.full((1, 16, 32), ROAD, np.uint8)
    labels[0, :3, :] = SKY                      # 3 of the first cell row's 8 rows: a minority there
    labels[0, 12, 21] = PEDESTRIAN              # one pixel in cell (1, 2) of 8x8 cells
    labels[0, 0:8, 0:5] = VEHICLE               # 40 of 64 pixels of cell (0, 0)
    grid = pool_semantic(labels, (2, 4))[0]
    assert grid[1, 2] == PEDESTRIAN and grid[0, 0] == VEHICLE
    assert grid[0, 1] == ROAD and grid[1, 0] == ROAD  # 5 of 8 rows road beats 3 of 8 sky
    # a grid that does not divide the image (88x200 onto 11x25 is 8x8; 64x144's stride-8 map onto it is not)
    big = np.full((2, 88, 200), ROAD, np.uint8)
    big[1, 40, 99] = PEDESTRIAN
    pooled = pool_semantic(big, (8, 18))
    assert (pooled[0] == ROAD).all() and (pooled[1] == PEDESTRIAN).sum() >= 1
    assert semantic_grid(64, 144) == (8, 18) and semantic_grid(88, 200) == (11, 25)
    with pytest.raises(ValueError, match="out of range"):
        pool_semantic(np.full((1, 8, 8), NUM_CLASSES, np.uint8), (1, 1))


def test_class_weights_favour_rare_classes_and_average_one():
    pooled = [np.array([[ROAD] * 90 + [SKY] * 9 + [PEDESTRIAN]], np.uint8)]
    w = class_weights(pooled)
    share = torch.zeros(NUM_CLASSES)
    share[ROAD], share[SKY], share[PEDESTRIAN] = 0.9, 0.09, 0.01
    assert w[PEDESTRIAN] > w[SKY] > w[ROAD]
    assert float((share * w).sum()) == pytest.approx(1.0, rel=1e-5)
    assert w[VEHICLE] == 20.0  # a class never seen gets the cap
    with pytest.raises(ValueError, match="no semantic labels"):
        class_weights([np.zeros((0,), np.uint8)])


def test_tapped_trunk_is_the_same_forward_with_its_stride_8_map():
    torch.manual_seed(0)
    trunk = MobileNetV2(0.5).eval()
    x = torch.randn(2, 3, 64, 144)
    final, tap = trunk.forward_tapped(x)
    torch.testing.assert_close(final, trunk(x))
    assert tap.shape == (2, trunk.tap_channels, 8, 18)


def _with_semantic(src: str) -> str:
    """A copy of the synthetic fixture whose episodes carry labels read off their images: the red
    obstacle box a vehicle, the upper half sky, the rest road."""
    out = scratch_dir("semantic_fixture")
    shutil.copytree(src, out, dirs_exist_ok=True)
    for f in sorted((out / "episodes").glob("*.npz")):
        with np.load(f, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        img = arrays["image"].astype(int)
        labels = np.full(img.shape[:3], ROAD, np.uint8)
        labels[:, : img.shape[1] // 2] = SKY
        red = (img[..., 0] > 110) & (img[..., 0] > img[..., 1] + 60) & (img[..., 0] > img[..., 2] + 60)
        labels[red] = VEHICLE
        arrays["semantic"] = labels
        np.savez_compressed(f, **arrays)
    return str(out)


def _train(out, data, **kw):
    base = dict(model="frame_planner", data=data, out=str(out), epochs=4, batch_size=16, lr=3e-3, seed=0,
                progress=False, fast_cpu="off")
    return run_training(TrainConfig(**{**base, **kw}), tiny_config("frame_planner", semantic_weight=1.0),
                        log=lambda *_: None)


@pytest.fixture(scope="module")
def semantic_run():
    """(labelled fixture, a trained semantic frame planner's run directory, its result)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    data = _with_semantic(fixture_dataset())
    out = scratch_dir("fp_semantic")
    res = _train(out, data)
    torch.set_num_threads(before)
    return data, out, res


def test_frame_planner_learns_the_labels_beside_its_plan_and_needs_them(semantic_run):
    data, out, res = semantic_run
    off = OfflineData(data, (H, W), frame_splits=("train",), semantic=True)
    eps = [ep for ep in off.split("train")]
    assert eps[0].semantic.shape == (len(eps[0]), *semantic_grid(H, W))
    assert any(bool((ep.semantic == VEHICLE).any()) for ep in eps)  # the obstacles are in the labels

    model, _ = load_model(out / "best.pt")
    assert model.semantic_head is not None and model.semantic_class_weight[VEHICLE] > model.semantic_class_weight[ROAD]
    model.eval()
    ep = eps[0]
    with torch.no_grad():
        logits = model(ep.frames, torch.as_tensor(ep.speed), torch.as_tensor(ep.command)).semantic
    predicted, target = logits.argmax(1), ep.semantic.long()
    assert float((predicted == target).float().mean()) > 0.9
    assert res.history[-1]["train_loss"] < 0.7 * res.history[0]["train_loss"], res.history

    with pytest.raises(ValueError, match="--semantic"):
        _train(scratch_dir("fp_no_labels"), fixture_dataset(), epochs=1)


def test_frame_perception_compares_stops_and_semantic_classes(semantic_run, tmp_path, capsys):
    from experiments.frame_perception import main

    data, out, _ = semantic_run
    plain = scratch_dir("fp_plain")
    run_training(TrainConfig(model="frame_planner", data=data, out=str(plain), epochs=1, batch_size=16, seed=0,
                             progress=False, fast_cpu="off"), tiny_config("frame_planner"), log=lambda *_: None)
    assert main(["--data", data, "--candidate", f"semantic={out / 'best.pt'}", f"plain={plain / 'best.pt'}",
                 "--out", str(tmp_path)]) == 0
    doc = json.loads((tmp_path / "frame_perception.json").read_text())
    sem, pl = doc["candidates"]["semantic"], doc["candidates"]["plain"]
    assert sem["samples"] == pl["samples"] > 0 and pl["semantic"] is None
    assert sem["semantic"]["sky"]["recall"] > 0.9 and sem["semantic"]["vehicle"]["cells"] > 0
    from agents.trajectory.stops import stop_samples
    eps = OfflineData(data, None).split("all")
    assert sem["stop_samples"] == sum(int(stop_samples(ep.speed, ep.plan[:, -1, 2]).sum()) for ep in eps)
    text = (tmp_path / "frame_perception.md").read_text()
    assert "| stop recall |" in text and "| vehicle |" in text
    with pytest.raises(SystemExit) as bad:
        main(["--data", data, "--candidate", "no_path"])
    assert bad.value.code == 2 and "NAME=CHECKPOINT" in capsys.readouterr().err
