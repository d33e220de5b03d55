"""Released checkpoints: half-precision weights that load weights-only and drive as the original."""

import pytest
import torch

from agents.registry import get as get_model
from agents.release import export_release, released
from agents.train.checkpoint import CheckpointError, load_model, read_checkpoint, save_checkpoint
from agents_helpers import H, W, scratch_dir, tiny_config


def test_release_is_half_precision_and_predicts_as_the_original():
    torch.manual_seed(0)
    cfg = tiny_config("vtgnet")
    model = get_model("vtgnet").make(cfg).eval()
    train = {"best_val": 0.5, "step": 7, "optimizer": {"x": 1},
             "config": {"split": [0.6, 0.2, 0.2], "seed": 3, "data": ["/home/me/data/a"]}}
    src = save_checkpoint(scratch_dir("rel") / "best.pt", "vtgnet", cfg, model, train)
    dst = export_release(src, scratch_dir("rel_out") / "vtgnet.pt", note="tiny")
    doc = read_checkpoint(dst)
    floats = [v for v in doc["state_dict"].values() if v.is_floating_point()]
    assert floats and all(v.dtype == torch.float16 for v in floats)
    assert "optimizer" not in doc["train"] and doc["train"]["step"] == 7 and doc["train"]["note"] == "tiny"
    assert doc["train"]["config"] == {"split": [0.6, 0.2, 0.2], "seed": 3}  # the split evaluate must use, no paths
    assert dst.stat().st_size < 0.6 * src.stat().st_size
    again, _ = load_model(dst)
    images = torch.randint(0, 256, (2, 12, 3, H, W), dtype=torch.uint8)
    motions = torch.randn(2, 12, 3)
    with torch.no_grad():
        a = model(images, motions, torch.tensor([0, 2])).trajectory
        b = again(images, motions, torch.tensor([0, 2])).trajectory
    assert next(again.parameters()).dtype == torch.float32
    assert torch.allclose(a, b, atol=2e-2, rtol=1e-2)


def test_a_tampered_release_is_refused(tmp_path):
    torch.manual_seed(0)
    cfg = tiny_config("cilrs")
    src = save_checkpoint(scratch_dir("rel2") / "best.pt", "cilrs", cfg, get_model("cilrs").make(cfg))
    dst = export_release(src, tmp_path / "cilrs.pt")
    doc = torch.load(dst, weights_only=True)
    key = next(k for k, v in doc["state_dict"].items() if v.is_floating_point())
    doc["state_dict"][key] = doc["state_dict"][key] + 1
    torch.save(doc, tmp_path / "bad.pt")
    with pytest.raises(CheckpointError, match="modified"):
        load_model(tmp_path / "bad.pt")


def test_unknown_release_names_the_released_ones():
    with pytest.raises(ValueError, match="cilrs_pp"):
        released("resnet")


@pytest.mark.parametrize("name, agent, max_bytes", [("vtgnet", "vtgnet", 80e6),
                                                    ("frame_planner", "frame_planner", 10e6),
                                                    ("cilrs", "cilrs", 10e6), ("cilrs_pp", "cilrs_pp", 10e6)])
def test_shipped_checkpoints_load_weights_only_and_make_their_agent(name, agent, max_bytes):
    from vtg_gym.agent import make_agent

    path = released(name)
    assert path.stat().st_size < max_bytes
    model, doc = load_model(path)
    assert doc["model"]["name"] == name and all(p.dtype == torch.float32 for p in model.parameters())
    drv = make_agent(agent)  # no checkpoint given: the released one
    assert drv.model_name == name
