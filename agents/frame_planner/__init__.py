"""The frame planner: a single-frame trajectory model that pretrains the frame encoder VTGNet shares."""

from agents.frame_planner.config import FramePlannerConfig
from agents.frame_planner.model import FramePlan, FramePlanner

__all__ = ["FramePlan", "FramePlanner", "FramePlannerConfig"]
