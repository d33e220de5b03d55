"""Closed-loop agents: trajectory models tracked by a per-vehicle PID, and end-to-end control models."""

from agents.closed_loop.drivers import (ControlAgent, TrajectoryAgent, cilrs_pp_agent, frame_planner_agent,
                                       vtgnet_hazard_agent)
from agents.closed_loop.oracle import ExpertPlanAgent
from agents.closed_loop.tracker import TRACKER_GAINS, TrackerGains, TrajectoryTracker

__all__ = ["ControlAgent", "cilrs_pp_agent", "frame_planner_agent", "ExpertPlanAgent", "TrajectoryAgent", "TRACKER_GAINS", "TrackerGains", "TrajectoryTracker",
           "vtgnet_hazard_agent"]
