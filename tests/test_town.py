"""Towns, the road graph and the route planner."""

import networkx as nx
import numpy as np
import pytest

from vtg_gym.envs.drive_env import DriveEnv
from vtg_gym.routing.command import Command
from vtg_gym.routing.planner import LanePoint, RoutePlanner
from vtg_gym.town import available_towns, load_town
from vtg_gym.town.layout import build_layout
from vtg_gym.town.road_graph import Turn
from vtg_gym.town.scenery import place_scenery
from vtg_gym.town.spec import load_town_spec


def test_two_towns_ship_with_the_package():
    assert {"Town01", "Town02"} <= set(available_towns())


@pytest.mark.parametrize("name", ["Town01", "Town02"])
def test_town_has_four_way_and_t_junctions_and_a_connected_graph(name):
    town = load_town(name)
    degrees = set(town.layout.junction_degree.values())
    assert 3 in degrees, "T junctions"
    assert 4 in degrees, "4-way junctions"
    assert nx.is_strongly_connected(town.graph.graph)
    turns = {lane.turn for lane in town.graph.lanes if lane.kind == "junction"}
    assert turns == {Turn.LEFT, Turn.RIGHT, Turn.STRAIGHT}
    kinds = {p.kind for p in town.props}
    assert {"lamp", "tree", "building", "fence"} <= kinds


def test_towns_differ_in_layout_and_look():
    a, b = load_town_spec("Town01"), load_town_spec("Town02")
    assert a.nodes != b.nodes and a.roads != b.roads
    assert a.style.building_colors != b.style.building_colors and a.style.lot_color != b.style.lot_color


def test_lanes_keep_right_at_full_scale():
    town = load_town("Town01")
    spec = town.spec
    assert spec.lane_width_m == pytest.approx(3.5)
    for lane in town.graph.road_lanes:
        a, b = (np.asarray(town.spec.nodes[n]) for n in lane.where)
        d = (b - a) / np.linalg.norm(b - a)
        offset = lane.points[len(lane.points) // 2] - a
        # Right-hand traffic: the lane lies half a lane to the right of the road's centre line.
        assert np.dot(offset, [d[1], -d[0]]) == pytest.approx(spec.lane_width_m / 2, abs=1e-6)
        assert town.layout.road_area.contains(__import__("shapely").geometry.Point(lane.points[0]))


def test_town_and_scenery_are_deterministic():
    layout = build_layout(load_town_spec("Town02"))
    assert place_scenery(layout, 3) == place_scenery(layout, 3)
    assert place_scenery(layout, 3) != place_scenery(layout, 4)


def test_props_stand_beside_the_road_not_on_it():
    town = load_town("Town01")
    from shapely.geometry import Point

    for prop in town.props:
        assert not town.layout.road_area.contains(Point(prop.position)), prop


def test_route_commands_switch_before_a_turn_and_back_after_it():
    town = load_town("Town01")
    planner = RoutePlanner(town.graph, command_distance_m=20.0)
    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(40):
        route = planner.random_route(rng, 150, 400)
        lanes = [town.graph.lanes[i] for i in route.lane_id]
        in_turn = np.array([lane.turn != Turn.STRAIGHT for lane in lanes])
        for i in np.flatnonzero(in_turn & ~np.r_[False, in_turn[:-1]]):
            turn_cmd = Command.LEFT if lanes[i].turn == Turn.LEFT else Command.RIGHT
            end = i + np.argmax(~in_turn[i:]) if (~in_turn[i:]).any() else len(in_turn)
            before = (route.s > route.s[i] - 20.0 + 1.0) & (np.arange(len(route.s)) < i)
            assert (route.command[before] == turn_cmd).all()
            assert (route.command[i:end] == turn_cmd).all()
            far_before = route.s < route.s[i] - 20.5
            if end < len(route.s) and far_before.any():
                assert route.command[end] == Command.STRAIGHT or route.s[end] > route.s[i] + 5
            checked += 1
    assert checked > 10


def test_astar_route_is_shortest_and_continuous():
    town = load_town("Town02")
    planner = RoutePlanner(town.graph)
    start = LanePoint(town.graph.road_lanes[0].id, 5)
    goal = LanePoint(town.graph.road_lanes[7].id, 10)
    route = planner.plan(start, goal)
    steps = np.linalg.norm(np.diff(route.xy, axis=0), axis=1)
    assert steps.max() < 1.0, "consecutive route points are close: the route is continuous"
    # A* agrees with Dijkstra on the lane graph.
    path = planner.lane_path(start, goal)
    best = min(town.graph.lanes[s].length + nx.dijkstra_path_length(town.graph.graph, s, goal.lane)
               for s in town.graph.successors(start.lane))
    assert sum(town.graph.lanes[i].length for i in path[1:]) == pytest.approx(best)


def test_route_length_bounds_are_respected_and_checked():
    planner = RoutePlanner(load_town("Town01").graph)
    rng = np.random.default_rng(1)
    for _ in range(10):
        assert 200 <= planner.random_route(rng, 200, 300).length <= 300
    with pytest.raises(ValueError, match="0 < min <= max"):
        planner.random_route(rng, 300, 200)


def test_a_short_range_that_random_pairs_miss_is_walked():
    """50-70 m: for the env's seed 5, 500 random start-goal pairs find no route of that length; the
    planner then drives on from a random start along the lane graph."""
    town = load_town("Town01")
    planner = RoutePlanner(town.graph)
    assert planner.walked_route(np.random.default_rng(0), 50, 70, 20, max_tries=0) is None
    for seed in range(6):
        rng = np.random.default_rng(seed)
        route = planner.walked_route(rng, 50, 70, 20)
        assert 50 <= route.length <= 70 and np.linalg.norm(route.goal - route.xy[0]) >= 20
        for a, b in zip(route.lane_path, route.lane_path[1:]):
            assert b in town.graph.successors(a)
        assert town.graph.lanes[route.lane_path[-1]].kind == "road"
    # the env's reset of seed 5 (once a ValueError) now drives a walked route
    env = DriveEnv(observation="state", route_length_m=(50.0, 70.0))
    env.reset(seed=5)
    assert 50 <= env.route.length <= 70
    env.close()
