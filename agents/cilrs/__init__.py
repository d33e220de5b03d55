"""CILRS and CILRS++ (the closed-loop end-to-end control baselines): one model, two training sets."""

from agents.cilrs.config import CILRSConfig
from agents.cilrs.loss import cilrs_loss
from agents.cilrs.model import CILRS, ControlOutput

__all__ = ["CILRS", "CILRSConfig", "ControlOutput", "cilrs_loss"]
