"""Global route planner: A* over the lane graph, from a start lane point to a goal lane point."""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx
import numpy as np

from vtg_gym.routing.route import Route
from vtg_gym.town.road_graph import RoadGraph


@dataclass(frozen=True)
class LanePoint:
    """A point on a lane: the lane's id and the index of its centre-line point."""

    lane: int
    index: int


class RoutePlanner:
    def __init__(self, graph: RoadGraph, command_distance_m: float = 20.0):
        self.graph = graph
        self.command_distance_m = command_distance_m

    def lane_path(self, start: LanePoint, goal: LanePoint) -> list[int]:
        """The shortest lane sequence from ``start`` to ``goal`` (A*, Euclidean heuristic)."""
        if start.lane == goal.lane and goal.index > start.index:
            return [start.lane]
        target = self.graph.lanes[goal.lane].points[0]

        def heuristic(a: int, _b: int) -> float:
            return float(np.linalg.norm(self.graph.lanes[a].points[-1] - target))

        best: list[int] | None = None
        best_cost = np.inf
        for nxt in self.graph.successors(start.lane):
            try:
                path = nx.astar_path(self.graph.graph, nxt, goal.lane, heuristic=heuristic, weight="weight")
            except nx.NetworkXNoPath:
                continue
            cost = sum(self.graph.lanes[i].length for i in path)
            if cost < best_cost:
                best, best_cost = [start.lane] + path, cost
        if best is None:
            raise ValueError(f"no route from lane {start.lane} to lane {goal.lane}")
        return best

    def plan(self, start: LanePoint, goal: LanePoint) -> Route:
        return Route(self.graph, self.lane_path(start, goal), start.index, goal.index, self.command_distance_m)

    def random_lane_point(self, rng: np.random.Generator, margin_m: float = 5.0) -> LanePoint:
        """A uniformly random point on a road lane (not in a junction), ``margin_m`` from its ends."""
        lanes = self.graph.road_lanes
        lengths = np.array([lane.length for lane in lanes])
        lane = lanes[int(rng.choice(len(lanes), p=lengths / lengths.sum()))]
        n = len(lane.points)
        k = int(round(margin_m / max(lane.length / (n - 1), 1e-6)))
        return LanePoint(lane.id, int(rng.integers(k, max(n - k, k + 1))))

    def random_route(self, rng: np.random.Generator, min_length_m: float, max_length_m: float,
                     max_tries: int = 500, min_goal_distance_m: float = 20.0) -> Route:
        """A route between random start and goal points whose length is in [min, max] metres and whose
        goal is at least ``min_goal_distance_m`` from its start in a straight line (a route round a
        block back to its start would otherwise look finished before it began).

        A random start and goal rarely lie a short range apart (50-70 m: about one seed in twenty found
        none in 500 tries), so after ``max_tries`` misses the route is walked instead (``walked_route``).
        Every route the pairs find is the same as before that fallback existed: it draws from ``rng``
        only where they found none."""
        if not 0 < min_length_m <= max_length_m:
            raise ValueError(f"route length range must satisfy 0 < min <= max, got [{min_length_m}, {max_length_m}]")
        min_goal = min(min_goal_distance_m, min_length_m / 2)
        for _ in range(max_tries):
            start, goal = self.random_lane_point(rng), self.random_lane_point(rng)
            route = self.plan(start, goal)
            if _fits(route, min_length_m, max_length_m, min_goal):
                return route
        route = self.walked_route(rng, min_length_m, max_length_m, min_goal, max_tries)
        if route is None:
            raise ValueError(f"no route of length [{min_length_m}, {max_length_m}] m found in {max_tries} tries "
                             "of each kind; the town may be too small for this range")
        return route

    def walked_route(self, rng: np.random.Generator, min_length_m: float, max_length_m: float,
                     min_goal_distance_m: float, max_tries: int = 500) -> Route | None:
        """A route driven on from a random start along random successor lanes until a length drawn in
        [min, max] is reached, its goal on the road lane where it is (None after ``max_tries`` walks
        that end in a dead end or too near their start)."""
        for _ in range(max_tries):
            start = self.random_lane_point(rng)
            target = float(rng.uniform(min_length_m, max_length_m))
            path, before = [start.lane], 0.0  # lanes so far; route length up to the last lane's first point
            while True:
                lane = self.graph.lanes[path[-1]]
                first = start.index if len(path) == 1 else 0
                along = before + lane.s[first:] - lane.s[first]
                if lane.kind == "road" and along[-1] >= target:
                    goal = first + int(np.searchsorted(along, target))
                    if goal > first:
                        route = Route(self.graph, path, start.index, goal, self.command_distance_m)
                        if _fits(route, min_length_m, max_length_m, min_goal_distance_m):
                            return route
                    break
                before = float(along[-1])
                successors = self.graph.successors(path[-1])
                if not successors:
                    break
                path.append(successors[int(rng.integers(len(successors)))])
        return None


def _fits(route: Route, min_length_m: float, max_length_m: float, min_goal_distance_m: float) -> bool:
    """The route's length is in [min, max] and its goal at least ``min_goal_distance_m`` from its start."""
    return bool(min_length_m <= route.length <= max_length_m
                and np.linalg.norm(route.goal - route.xy[0]) >= min_goal_distance_m)
