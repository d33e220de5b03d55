"""The built-in models, registered by name (see ``agents.registry``)."""

from __future__ import annotations

from agents.baselines import CnnFc, CnnFcConfig, CnnLstm, CnnLstmConfig, CnnStateFc, CnnStateFcConfig
from agents.cilrs import CILRS, CILRSConfig
from agents.frame_planner import FramePlanner, FramePlannerConfig
from agents.registry import ModelSpec, register
from agents.vtgnet import M0, M1, M2, M3, VTGNet, VTGNetConfig

register(ModelSpec("vtgnet", "VTGNet (M0): attention, 3-layer LSTM, trajectory + uncertainty",
                   VTGNetConfig, lambda c: VTGNet(c, M0), "trajectory", "trajectory"))
register(ModelSpec("cnn_fc", "CNN-FC baseline: 12 frame features -> FC", CnnFcConfig, CnnFc,
                   "trajectory", "trajectory"))
register(ModelSpec("cnn_lstm", "CNN-LSTM baseline: 12 frame features -> 3-layer LSTM -> FC",
                   CnnLstmConfig, CnnLstm, "trajectory", "trajectory"))
register(ModelSpec("cnnstate_fc", "CNNState-FC baseline: frame and motion features -> FC",
                   CnnStateFcConfig, CnnStateFc, "trajectory", "trajectory"))
register(ModelSpec("m1", "ablation M1: VTGNet without uncertainty", VTGNetConfig,
                   lambda c: VTGNet(c, M1), "trajectory", "trajectory"))
register(ModelSpec("m2", "ablation M2: M1 without attention", VTGNetConfig,
                   lambda c: VTGNet(c, M2), "trajectory", "trajectory"))
register(ModelSpec("m3", "ablation M3: M2 with separate LSTMs for images and motion", VTGNetConfig,
                   lambda c: VTGNet(c, M3), "trajectory", "trajectory"))
register(ModelSpec("cilrs", "CILRS: image + speed -> control per command; noise-free samples only",
                   CILRSConfig, CILRS, "control", "noise_free"))
register(ModelSpec("cilrs_pp", "CILRS++: CILRS trained on all samples incl. recovery (expert labels)",
                   CILRSConfig, CILRS, "control", "all"))
register(ModelSpec("frame_planner", "frame planner: one frame + speed + command -> the expert's plan and lane pose; "
                   "pretrains the frame encoder (--init-encoder)", FramePlannerConfig, FramePlanner, "frame", "plan"))
