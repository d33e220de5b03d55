"""Other road users in the expert's path: whom to follow, whom to stop for.

The path is a corridor along the route ahead of the ego: an obstacle is *in* it when its footprint
comes within ``ego_width / 2 + margin`` of the route's centre line. Each obstacle is extrapolated at
constant velocity over a short horizon, so a pedestrian stepping onto the road or a vehicle crossing a
junction is seen before it gets there; it counts only if it occupies the path around the time the ego
would reach that spot. The answer is a speed limit: follow a vehicle already in the path at a time
gap, and stop ``stop_gap_m`` short of anything else.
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
        j_in = int(np.argmax(inside))
        if inside[0]:  # in the path now: follow it (or stop behind it)
            if gap[0] < -0.5:
                continue  # beside or behind the front bumper: not ahead of us
            v_lead = max(float(vel @ t_near[0]), 0.0) if ob.kind == CollisionClass.VEHICLE else 0.0
            want_gap = cfg.stop_gap_m + cfg.time_gap_s * v_lead
            dist = float(gap[0])
            if dist >= want_gap:
                v = float(np.sqrt(v_lead ** 2 + 2.0 * cfg.comfort_decel_m_s2 * (dist - want_gap)))
            else:
                v = v_lead * float(np.clip((dist - cfg.stop_gap_m) / max(want_gap - cfg.stop_gap_m, 1e-3), 0.0, 1.0))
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
            v = float(np.sqrt(2.0 * cfg.comfort_decel_m_s2 * max(dist - cfg.stop_gap_m, 0.0)))
            closing = ego_speed
        room = dist - cfg.stop_gap_m * 0.5
        need = closing ** 2 / (2.0 * room) if room > 0.1 else (50.0 if closing > 0.1 else 0.0)
        if v < best.speed_m_s:
            best = ObstacleLimit(v, max(need, best.required_decel_m_s2), dist, ob)
        else:
            best = ObstacleLimit(best.speed_m_s, max(need, best.required_decel_m_s2), best.distance_m, best.blocker)
    return best
