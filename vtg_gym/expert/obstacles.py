"""Other road users in the expert's path: whom to follow, whom to stop for.

The path is a corridor along the route ahead of the ego: an obstacle is *in* it when its footprint
comes within ``ego_width / 2 + margin`` of the route's centre line (a person standing still, e.g.
waiting at the kerb, gets no extra pedestrian margin). Each obstacle is predicted over a short
horizon -- along its ``Obstacle.path`` when the traffic tells it, else at constant velocity -- so a
pedestrian stepping onto the road is seen before it gets there; it counts only if it occupies the path
around the time the ego would reach that spot (accelerating, from a stop: ``arrival_accel_m_s2``). A
vehicle whose way ahead is known counts here only while it is in the path: where its way will cross
the ego's is ``vtg_gym.expert.conflicts``'. The answer is a speed limit: follow a vehicle already in
the path at a time gap, and stop ``stop_gap_m`` short of anything else (``crossing_gap_m`` more for a
vehicle turning across the path; a standing vehicle that the ego's footprint, swept along the route,
clears by ``creep_clearance_m`` is passed at creep speed).
``sweep_limit`` adds the ego's own swept footprint along the path it will actually drive (off the
route after a perturbation, or half-way round a turn).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vtg_gym.expert.config import ExpertConfig
from vtg_gym.expert.paths import arrival_times, first_hit, predict, route_poses, within_reach
from vtg_gym.routing.route import Route
from vtg_gym.traffic import obb
from vtg_gym.traffic.base import Obstacle
from vtg_gym.traffic.corridor import track_against_route
from vtg_gym.collision import CollisionClass


@dataclass(frozen=True)
class ObstacleLimit:
    """The speed the obstacles allow now, and the braking needed to stop in time."""

    speed_m_s: float  # inf when nothing is in the way
    required_decel_m_s2: float  # deceleration needed to stop stop_gap_m short of the nearest blocker
    distance_m: float  # front bumper to the nearest blocker along the route (inf if none)
    blocker: Obstacle | None


NO_LIMIT = ObstacleLimit(np.inf, 0.0, np.inf, None)


def sweep_limit(centres: np.ndarray, yaws: np.ndarray, dist: np.ndarray, times: np.ndarray, ego_length: float,
                ego_width: float, ego_speed: float, obstacles: list[Obstacle], cfg: ExpertConfig) -> ObstacleLimit:
    """The limit from the ego's own swept footprint along poses ``centres``/``yaws`` that it reaches
    after ``dist`` [m] at ``times`` [s] (its intended path, see ``paths.rollout``): stop
    ``stop_gap_m / 2`` short of the first pose whose footprint, grown by ``heading_box_margin_m``,
    overlaps anyone where they will be then."""
    m = cfg.heading_box_margin_m
    k, ob = first_hit(centres, yaws, ego_length / 2 + m, ego_width / 2 + m, obstacles, times,
                      cfg.sweep_time_margin_s)
    if k < 0:
        return NO_LIMIT
    d = float(dist[max(k - 1, 0)])  # how far the ego can go before it touches
    room = max(d - cfg.stop_gap_m / 2.0, 0.0)
    v = float(np.sqrt(2.0 * cfg.comfort_decel_m_s2 * room))
    need = ego_speed ** 2 / (2.0 * room) if room > 0.1 else (50.0 if ego_speed > 0.1 else 0.0)
    return ObstacleLimit(v, need, d, ob)


def combine(a: ObstacleLimit, b: ObstacleLimit) -> ObstacleLimit:
    """The stricter of two limits (the lower speed, with its distance and blocker) and the harder braking."""
    low = a if a.speed_m_s <= b.speed_m_s else b
    return ObstacleLimit(low.speed_m_s, max(a.required_decel_m_s2, b.required_decel_m_s2), low.distance_m, low.blocker)


def _creep_clear(route: Route, s_ego: float, ego_length: float, ego_width: float, ob: Obstacle,
                 clearance: float, beyond_m: float) -> bool:
    """Whether the ego's footprint, grown by ``clearance``, swept along the route from ``s_ego`` until
    its rear is ``beyond_m`` past its front now, stays clear of the (standing) obstacle's footprint."""
    centres, yaws, _ = route_poses(route, s_ego, beyond_m + ego_length)
    n = len(yaws)
    hit = obb.overlap(centres, yaws, np.full(n, ego_length / 2 + clearance), np.full(n, ego_width / 2 + clearance),
                      np.asarray(ob.position, float)[None, :], np.full(n, ob.yaw), np.full(n, ob.length / 2),
                      np.full(n, ob.width / 2))
    return not hit.any()


def obstacle_limit(route: Route, s_ego: float, ego_speed: float, ego_length: float, ego_width: float,
                   obstacles: list[Obstacle], cfg: ExpertConfig, v_cap_m_s: float = np.inf) -> ObstacleLimit:
    """The speed limit [m/s] that the obstacles impose on an ego at route arc length ``s_ego``.
    ``v_cap_m_s``: the fastest the ego will go (for when it gets somewhere: it accelerates at
    ``arrival_accel_m_s2`` up to that). Vehicles with a known way ahead (``Obstacle.path``) count here
    only while they are in the path; where their way will cross the ego's is ``conflicts.yield_limit``'s."""
    if not obstacles:
        return NO_LIMIT
    front = s_ego + ego_length / 2.0
    lo = int(np.searchsorted(route.s, front - 0.5))
    hi = int(np.searchsorted(route.s, front + cfg.preview_m))
    if hi - lo < 2:
        return NO_LIMIT
    pts, yaw, s = route.xy[lo:hi], route.yaw[lo:hi], route.s[lo:hi]
    tangent = np.stack([np.cos(yaw), np.sin(yaw)], 1)
    times = np.arange(0.0, cfg.prediction_horizon_s + 1e-9, cfg.prediction_step_s)
    best = NO_LIMIT
    grow = ego_width / 2.0 + cfg.corridor_margin_m + cfg.pedestrian_margin_m
    for ob in within_reach(obstacles, pts.min(axis=0) - grow, pts.max(axis=0) + grow, cfg.prediction_horizon_s):
        vel = np.asarray(ob.velocity, float)
        centres, ob_yaw = predict(ob, times)  # J x 2, J
        near, lateral, along, lat_extent, lon_extent, heading = track_against_route(
            pts, yaw, tangent, centres, ob_yaw, ob.length, ob.width)
        t_near = tangent[near]
        speed = float(np.hypot(*vel))
        walking = ob.kind == CollisionClass.PEDESTRIAN and speed >= cfg.standing_speed_m_s
        # A person standing still (at the kerb, waiting for us to pass) gets no extra margin: walkers
        # step out only where we can still stop, and then they move.
        margin = cfg.corridor_margin_m + (cfg.pedestrian_margin_m if walking else 0.0)
        # Outside the window's ends the nearest point is an end point: only count what lies beside the window.
        inside = (lateral - lat_extent < ego_width / 2.0 + margin) & (np.abs(along) < lon_extent + 1.0)
        if not inside.any():
            continue
        s_obs = s[near] + along - lon_extent  # the obstacle's near edge along the route
        gap = s_obs - front
        crossing = ob.kind == CollisionClass.VEHICLE and np.cos(heading[0]) < np.cos(np.radians(cfg.crossing_angle_deg))
        stop_gap = cfg.stop_gap_m + (cfg.crossing_gap_m if crossing else 0.0)  # keep out of its swept turn
        j_in = int(np.argmax(inside))
        if inside[0]:  # in the path now: follow it (or stop behind it)
            if gap[0] < -0.5:
                continue  # beside or behind the front bumper: not ahead of us
            standing = speed < cfg.standing_speed_m_s
            clearance = lateral[0] - lat_extent[0] - ego_width / 2.0
            if (standing and ob.kind == CollisionClass.VEHICLE and clearance > cfg.creep_clearance_m
                    and _creep_clear(route, s_ego, ego_length, ego_width, ob, cfg.creep_clearance_m,
                                     float(gap[0]) + lon_extent[0] * 2.0)):
                v = cfg.creep_speed_kmh / 3.6  # room to pass beside it: creep by rather than wait for it
                if v < best.speed_m_s:
                    best = ObstacleLimit(v, best.required_decel_m_s2, float(gap[0]), ob)
                continue
            v_lead = max(float(vel @ t_near[0]), 0.0) if ob.kind == CollisionClass.VEHICLE else 0.0
            want_gap = stop_gap + cfg.time_gap_s * v_lead
            dist = float(gap[0])
            if dist >= want_gap:
                v = float(np.sqrt(v_lead ** 2 + 2.0 * cfg.comfort_decel_m_s2 * (dist - want_gap)))
            else:
                v = v_lead * float(np.clip((dist - stop_gap) / max(want_gap - stop_gap, 1e-3), 0.0, 1.0))
            closing = max(ego_speed - v_lead, 0.0)
        else:  # will enter the path: count it if it is there about when we would be
            if ob.kind == CollisionClass.VEHICLE and len(ob.path) >= 2:
                continue  # its way is known: conflicts.yield_limit decides who goes first
            dist = float(gap[j_in])
            if dist < -0.5:
                continue
            t_in = times[j_in]
            t_ego = float(arrival_times(np.array([max(dist, 0.0)]), ego_speed, cfg.arrival_accel_m_s2, v_cap_m_s)[0])
            still_in = inside[j_in:]
            t_out = times[j_in + int(np.argmin(still_in))] if not still_in.all() else np.inf
            if t_in > t_ego + 1.0 or t_out < t_ego - 1.0:
                continue
            v = float(np.sqrt(2.0 * cfg.comfort_decel_m_s2 * max(dist - stop_gap, 0.0)))
            closing = ego_speed
        room = dist - cfg.stop_gap_m * 0.5
        need = closing ** 2 / (2.0 * room) if room > 0.1 else (50.0 if closing > 0.1 else 0.0)
        if v < best.speed_m_s:
            best = ObstacleLimit(v, max(need, best.required_decel_m_s2), dist, ob)
        else:
            best = ObstacleLimit(best.speed_m_s, max(need, best.required_decel_m_s2), best.distance_m, best.blocker)
    return best
