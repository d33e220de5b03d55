"""The road graph: directed lanes (right-hand traffic) and how they connect.

A ``Lane`` is a directed centre-line polyline sampled every ``LANE_SPACING_M`` metres. Road lanes run
along a road between two junctions; junction lanes (connectors) cross a junction from an incoming
road lane to an outgoing one and carry the manoeuvre they make (straight, left or right). The graph's
vertices are lanes, its edges "may continue onto".
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import networkx as nx
import numpy as np

from vtg_gym.geometry import arc_lengths, headings, wrap_angle

LANE_SPACING_M = 0.5


class Turn(str, Enum):
    """The manoeuvre a lane makes; road lanes are STRAIGHT."""

    STRAIGHT = "straight"
    LEFT = "left"
    RIGHT = "right"

    @staticmethod
    def from_heading_change(delta: float, threshold: float = np.radians(30.0)) -> "Turn":
        """Classify a heading change (rad, counter-clockwise positive) as a turn."""
        if delta > threshold:
            return Turn.LEFT
        if delta < -threshold:
            return Turn.RIGHT
        return Turn.STRAIGHT


@dataclass
class Lane:
    """A directed lane centre line. ``points`` N x 2 in metres; ``s`` cumulative length; ``yaw`` heading."""

    id: int
    kind: str  # "road" or "junction"
    turn: Turn
    points: np.ndarray
    where: tuple[str, ...]  # (from_node, to_node) for road lanes, (node,) for junction lanes
    s: np.ndarray = field(init=False)
    yaw: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.s = arc_lengths(self.points)
        self.yaw = headings(self.points)

    @property
    def length(self) -> float:
        return float(self.s[-1])

    @property
    def heading_change(self) -> float:
        return float(wrap_angle(self.yaw[-1] - self.yaw[0]))


class RoadGraph:
    """Lanes and their successors, with a nearest-lane query."""

    def __init__(self, lanes: list[Lane], successors: dict[int, list[int]]):
        self.lanes = lanes
        self.graph = nx.DiGraph()
        for lane in lanes:
            self.graph.add_node(lane.id, length=lane.length)
        for a, nexts in successors.items():
            for b in nexts:
                self.graph.add_edge(a, b, weight=lanes[b].length)
        self._pts = np.concatenate([lane.points for lane in lanes])
        self._pt_lane = np.concatenate([np.full(len(lane.points), lane.id) for lane in lanes])
        self._pt_idx = np.concatenate([np.arange(len(lane.points)) for lane in lanes])
        self._pt_yaw = np.concatenate([lane.yaw for lane in lanes])

    def successors(self, lane_id: int) -> list[int]:
        return list(self.graph.successors(lane_id))

    def predecessors(self, lane_id: int) -> list[int]:
        return list(self.graph.predecessors(lane_id))

    @property
    def road_lanes(self) -> list[Lane]:
        return [lane for lane in self.lanes if lane.kind == "road"]

    def nearest(self, xy: np.ndarray, yaw: float | None = None, max_heading_error: float = np.pi / 2) -> tuple[int, int, float]:
        """The lane point nearest to ``xy`` (optionally with a heading within ``max_heading_error`` of ``yaw``).

        Returns (lane_id, point_index, distance_m).
        """
        d = np.linalg.norm(self._pts - np.asarray(xy)[None, :2], axis=1)
        if yaw is not None:
            d = np.where(np.abs(wrap_angle(self._pt_yaw - yaw)) <= max_heading_error, d, np.inf)
        k = int(np.argmin(d))
        return int(self._pt_lane[k]), int(self._pt_idx[k]), float(d[k])
