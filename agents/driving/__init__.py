"""Driving with a trained trajectory model: one CNN pass per control step, via rolling buffers."""

from agents.driving.feature_buffer import RollingFeatureBuffer
from agents.driving.motion_history import MotionHistory
from agents.driving.planner import TrajectoryPlanner

__all__ = ["RollingFeatureBuffer", "MotionHistory", "TrajectoryPlanner"]
