"""Other road users in the expert's path: whom to follow, whom to stop for.

The path is a corridor along the route ahead of the ego: an obstacle is *in* it when its footprint
comes within ``ego_width / 2 + margin`` of the route's centre line. Each obstacle is extrapolated at
constant velocity over a short horizon, so a pedestrian stepping onto the road or a vehicle crossing a
junction is seen before it gets there; it counts only if it occupies the path around the time the ego
would reach that spot. The answer is a speed limit: follow a vehicle already in the path at a time
gap, and stop ``stop_gap_m`` short of anything else (``crossing_gap_m`` more for a vehicle turning across
the path; a standing vehicle that leaves ``creep_clearance_m`` beside the ego is passed at creep speed).
``heading_box_limit`` adds a box along the ego's own heading, for when noise has pushed it off route.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vtg_gym.expert.config import ExpertConfig
from vtg_gym.routing.route import Route
from vtg_gym.traffic.base import Obstacle
from vtg_gym.world.collision import CollisionClass


@dataclass(frozen=True)
class ObstacleLimit:
    """The speed the obstacles allow now, and the braking needed to stop in time."""

    speed_m_s: float  # inf when nothing is in the way
    required_decel_m_s2: float  # deceleration needed to stop stop_gap_m short of the nearest blocker
    distance_m: float  # front bumper to the nearest blocker along the route (inf if none)
    blocker: Obstacle | None


NO_LIMIT = ObstacleLimit(np.inf, 0.0, np.inf, None)


def heading_box_limit(ego_xy: np.ndarray, ego_yaw: float, ego_speed: float, ego_length: float, ego_width: float,
                      obstacles: list[Obstacle], cfg: ExpertConfig) -> ObstacleLimit:
    """The limit from the safety box straight ahead of the ego along its own heading (see
    ``ExpertConfig.heading_box_s``): stop ``stop_gap_m / 2`` short of anything inside it."""
    if not obstacles:
        return NO_LIMIT
    fwd = np.array([np.cos(ego_yaw), np.sin(ego_yaw)])
    left = np.array([-fwd[1], fwd[0]])
    front = np.asarray(ego_xy, float)[:2] + fwd * ego_length / 2.0
    length = max(5.0, ego_speed * cfg.heading_box_s)
    best = NO_LIMIT
    for ob in obstacles:
        rel = np.asarray(ob.position, float) - front
        along, lateral = float(rel @ fwd), float(rel @ left)
        rel_yaw = ob.yaw - ego_yaw
        lat_ext = ob.length / 2 * abs(np.sin(rel_yaw)) + ob.width / 2 * abs(np.cos(rel_yaw))
        lon_ext = ob.length / 2 * abs(np.cos(rel_yaw)) + ob.width / 2 * abs(np.sin(rel_yaw))
        dist = along - lon_ext
        if dist < -0.5 or dist > length or abs(lateral) - lat_ext > ego_width / 2 + cfg.heading_box_margin_m:
            continue
        room = max(dist - cfg.stop_gap_m / 2.0, 0.0)
        v = float(np.sqrt(2.0 * cfg.comfort_decel_m_s2 * room))
        need = ego_speed ** 2 / (2.0 * room) if room > 0.1 else (50.0 if ego_speed > 0.1 else 0.0)
        if v < best.speed_m_s:
            best = ObstacleLimit(v, max(need, best.required_decel_m_s2), dist, ob)
    return best


def obstacle_limit(route: Route, s_ego: float, ego_speed: float, ego_length: float, ego_width: float,
                   obstacles: list[Obstacle], cfg: ExpertConfig) -> ObstacleLimit:
    """The speed limit [m/s] that the obstacles impose on an ego at route arc length ``s_ego``."""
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
    reach = cfg.preview_m + 10.0 + 15.0 * cfg.prediction_horizon_s
    ego_xy = route.xy[min(lo, len(route.xy) - 1)]
    best = NO_LIMIT
    for ob in obstacles:
        pos, vel = np.asarray(ob.position, float), np.asarray(ob.velocity, float)
        if np.linalg.norm(pos - ego_xy) > reach:
            continue
        centres = pos[None, :] + times[:, None] * vel[None, :]  # J x 2
        d = np.linalg.norm(centres[:, None, :] - pts[None, :, :], axis=2)  # J x M
        near = np.argmin(d, axis=1)
        rel = centres - pts[near]
        t_near = tangent[near]
        lateral = np.abs(t_near[:, 0] * rel[:, 1] - t_near[:, 1] * rel[:, 0])
        along = t_near[:, 0] * rel[:, 0] + t_near[:, 1] * rel[:, 1]
        heading = ob.yaw - yaw[near]
        half_l, half_w = ob.length / 2.0, ob.width / 2.0
        lat_extent = half_l * np.abs(np.sin(heading)) + half_w * np.abs(np.cos(heading))
        lon_extent = half_l * np.abs(np.cos(heading)) + half_w * np.abs(np.sin(heading))
        margin = cfg.corridor_margin_m + (cfg.pedestrian_margin_m if ob.kind == CollisionClass.PEDESTRIAN else 0.0)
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
            standing = float(np.hypot(*vel)) < 0.3
            clearance = lateral[0] - lat_extent[0] - ego_width / 2.0
            if standing and ob.kind == CollisionClass.VEHICLE and clearance > cfg.creep_clearance_m:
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
            dist = float(gap[j_in])
            if dist < -0.5:
                continue
            t_in = times[j_in]
            t_ego = dist / max(ego_speed, 1.0)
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
