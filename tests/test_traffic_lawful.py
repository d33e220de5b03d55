"""Dynamic traffic stays lawful on its own: the ego is parked in a lot far from the roads and the
busiest traffic (density 1) runs for 2,000 control steps in each town. Checked at every step: no
vehicle overlaps another vehicle or a pedestrian, pedestrians are on the sidewalks unless they are
crossing (and then on the road), nobody jumps, and (every 10th step) vehicles are on a lane centre
line heading along it."""

import gymnasium as gym
import numpy as np
import pytest
from shapely import contains_xy

import vtg_gym  # noqa: F401
from vtg_gym.geometry import wrap_angle
from vtg_gym.traffic import obb
from vtg_gym.traffic.pedestrians import Mode

STEPS = 2000


def park_ego(env) -> None:
    """Put the ego vehicle at rest in the lot at the town's south-west corner, 40 m from any road."""
    x0, y0, _, _ = env.unwrapped.town.layout.bounds
    env.unwrapped.world.ego.reset(np.array([x0 + 5.0, y0 + 5.0]), 0.0)


def lane_offsets(graph, xy: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Distance of each pose to the nearest lane point heading within 0.5 rad of it."""
    pts = np.concatenate([lane.points for lane in graph.lanes])
    hdg = np.concatenate([lane.yaw for lane in graph.lanes])
    d = np.linalg.norm(pts[None, :, :] - xy[:, None, :], axis=2)
    d = np.where(np.abs(wrap_angle(hdg[None, :] - yaw[:, None])) < 0.5, d, np.inf)
    return d.min(axis=1)


@pytest.mark.parametrize("town", ["Town01", "Town02"])
def test_traffic_runs_2000_steps_without_collisions_in_lanes_and_on_sidewalks(town):
    env = gym.make("vtg_gym/Drive-v0", town=town, traffic="dynamic", traffic_density=1.0, camera_enabled=False,
                   time_limit_extra_s=1e6, off_route_m=0.0)
    try:
        env.reset(seed=5)
        park_ego(env)
        base = env.unwrapped
        traffic = base.world.traffic
        fleet, crowd = traffic.fleet, traffic.crowd
        layout = base.town.layout
        sidewalk = layout.sidewalk_area.buffer(0.05)
        ground = layout.road_area.union(layout.sidewalk_area).buffer(0.05)
        assert fleet.active.sum() == traffic.n_vehicles >= 25 and crowd.active.sum() == traffic.n_pedestrians >= 40
        dt = base.config.dt
        v_max = fleet.cfg.desired_speed_m_s[1] * dt + 1e-6
        p_max = crowd.cfg.walk_speed_m_s[1] * dt * 1.01  # (1 %: the loops' arc length is sampled)
        prev_v, prev_p = fleet.xy.copy(), crowd.xy.copy()
        speeds, crossing_seen, worst_lane = [], 0, 0.0
        for k in range(STEPS):
            _, _, term, trunc, info = env.step(np.array([0.0, 0.0, 1.0], np.float32))
            assert not (term or trunc) and info["collision"] == "none", (k, info.get("outcome"))
            fp = fleet.footprints()
            i, j = np.triu_indices(len(fp), 1)
            vv = obb.overlap(fp.centre[i], fp.yaw[i], fp.half_l[i], fp.half_w[i],
                             fp.centre[j], fp.yaw[j], fp.half_l[j], fp.half_w[j])
            assert not vv.any(), f"step {k}: vehicles overlap: {list(zip(i[vv], j[vv]))}"
            people = np.flatnonzero(crowd.active)
            close = np.linalg.norm(fp.centre[:, None, :] - crowd.xy[None, people, :], axis=2) < 3.5
            a, b = np.nonzero(close)
            b = people[b]
            vp = obb.overlap(fp.centre[a], fp.yaw[a], fp.half_l[a], fp.half_w[a],
                             crowd.xy[b], crowd.yaw[b], np.full(len(b), 0.15), np.full(len(b), 0.25))
            assert not vp.any(), f"step {k}: a vehicle overlaps a pedestrian"
            walking = people[crowd.mode[people] != Mode.CROSS]
            crossing = people[crowd.mode[people] == Mode.CROSS]
            on_walk = contains_xy(sidewalk, crowd.xy[walking, 0], crowd.xy[walking, 1])
            assert on_walk.all(), f"step {k}: off the sidewalk"
            on_ground = contains_xy(ground, crowd.xy[crossing, 0], crowd.xy[crossing, 1])
            assert on_ground.all(), f"step {k}: crossing off the road"
            crossing_seen += len(crossing)
            assert np.linalg.norm(fleet.xy - prev_v, axis=1)[fleet.active].max() <= v_max, f"step {k}: a vehicle jumped"
            moved = np.linalg.norm(crowd.xy - prev_p, axis=1)[crowd.active]
            assert moved.max() <= p_max, f"step {k}: a pedestrian jumped"
            prev_v, prev_p = fleet.xy.copy(), crowd.xy.copy()
            if k % 10 == 0:
                act = fleet.active
                worst_lane = max(worst_lane, float(lane_offsets(base.town.graph, fleet.xy[act], fleet.yaw[act]).max()))
            speeds.append(fleet.v[fleet.active].mean())
        assert worst_lane < 0.3, f"a vehicle was {worst_lane:.2f} m off its lane's centre line"
        # It is traffic, not a still life: vehicles drive through junctions, people cross roads.
        assert np.mean(speeds) > 2.5
        assert fleet.junctions.granted_total > 100
        assert crowd.counts["junction"] > 10 and crossing_seen > 0
    finally:
        env.close()
