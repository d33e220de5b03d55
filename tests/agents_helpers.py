"""Shared helpers of the agents tests: tiny model configs and a cached synthetic fixture dataset."""

from __future__ import annotations

import atexit
import functools
import shutil
import tempfile
from pathlib import Path

import pytest
import torch

from agents.baselines import CnnFcConfig, CnnLstmConfig, CnnStateFcConfig
from agents.cilrs import CILRSConfig
from agents.frame_planner import FramePlannerConfig
from agents.data.synthetic import SyntheticConfig, write_fixture
from agents.vtgnet import VTGNetConfig

H, W = 32, 48
TINY_ENCODER = dict(input_height=H, input_width=W, width_mult=0.25, feature_dim=24, feature_dropout=0.0)


def tiny_vtgnet_config(**kw) -> VTGNetConfig:
    base = dict(TINY_ENCODER, motion_dim=8, lstm_hidden=16, lstm_layers=3, attention_widths=(32, 16, 8), head_hidden=16)
    return VTGNetConfig(**{**base, **kw})


def tiny_config(name: str, **kw):
    """A tiny config for any registered model."""
    if name in ("vtgnet", "m1", "m2", "m3"):
        return tiny_vtgnet_config(**kw)
    table = {
        "cnn_fc": lambda: CnnFcConfig(**{**TINY_ENCODER, "fc_widths": (32, 16), **kw}),
        "cnn_lstm": lambda: CnnLstmConfig(**{**TINY_ENCODER, "lstm_hidden": 16, "head_hidden": 16, **kw}),
        "cnnstate_fc": lambda: CnnStateFcConfig(**{**TINY_ENCODER, "motion_dim": 8, "fc_widths": (32, 16), **kw}),
        "cilrs": lambda: CILRSConfig(**{**TINY_ENCODER, "speed_dim": 8, "join_dim": 16, "branch_hidden": 16,
                                        "speed_head_hidden": 16, **kw}),
    }
    table["cilrs_pp"] = table["cilrs"]
    table["frame_planner"] = lambda: FramePlannerConfig(**{**TINY_ENCODER, "speed_dim": 8, "head_hidden": 16, **kw})
    return table[name]()


_ROOT = Path(tempfile.mkdtemp(prefix="agents_tests_"))
atexit.register(shutil.rmtree, _ROOT, ignore_errors=True)


@functools.lru_cache(maxsize=None)
def fixture_dataset(episodes: int = 5, steps: int = 160, noise: bool = True, seed: int = 0) -> str:
    """Path of a synthetic dataset at the tiny models' input size (written once per test session)."""
    path = _ROOT / f"fixture_{episodes}_{steps}_{int(noise)}_{seed}"
    return write_fixture(SyntheticConfig(out=str(path), episodes=episodes, steps=steps, height=H, width=W,
                                         noise=noise, seed=seed))


def scratch_dir(name: str) -> Path:
    p = Path(tempfile.mkdtemp(prefix=name + "_", dir=_ROOT))
    return p


@pytest.fixture
def single_thread():
    """Tiny models run fastest (and steadiest on a shared machine) on one torch thread."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    torch.set_flush_denormal(True)
    yield
    torch.set_num_threads(before)
