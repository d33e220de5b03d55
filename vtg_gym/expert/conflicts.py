"""Right of way against vehicles whose way ahead (``Obstacle.path``) crosses or merges into the ego's.

Traffic vehicles never drive into anything in their path, the ego included (``vtg_gym.traffic``), so
the ego stopping *inside* another vehicle's swept path makes that vehicle wait for it; if the ego stops
there because it yields to that very vehicle, both wait until the time limit. The rule here keeps the
ego out of that trap, with the exact swept footprints rather than generous margins:

1. The *conflict zone* along the ego's route is where the ego's footprint (centred on the route) comes
   within the other's half width plus ``ExpertConfig.conflict_margin_m`` of the other's path; along the
   other's path it is where its centre line meets the ego's swept footprint (its own length added at
   both ends). A zone longer than ``conflict_zone_cap_m`` (a merge onto one lane) counts only that long:
   after it, whoever is behind follows.
2. Both are timed through their zones: the ego from its speed, accelerating at ``arrival_accel_m_s2`` up
   to the speed its curves allow; the other at its speed (entering as if accelerating at
   ``other_accel_m_s2``, so a vehicle that is just starting counts; a standing one may stay in the zone).
   A vehicle already on the route going the ego's way is a leader (followed, ``obstacles``) or a
   follower, not a conflict.
3. If the two occupancy intervals overlap (within ``conflict_time_margin_s``), the ego yields: it stops
   ``yield_gap_m`` short of the zone (or right away, when it is nearer) -- outside the other's swept
   path, so the other can pass -- when it can stop before the zone braking at most
   ``max_gate_decel_m_s2``. If it cannot (or its footprint already touches the zone), it goes on: the other vehicle, holding its junction grant or not, waits for an ego in its path.
"""

from __future__ import annotations

import numpy as np

from vtg_gym.expert.config import ExpertConfig
from vtg_gym.expert.obstacles import NO_LIMIT, ObstacleLimit
from vtg_gym.expert.paths import arrival_times
from vtg_gym.traffic import obb
from vtg_gym.traffic.base import Obstacle
from vtg_gym.collision import CollisionClass

#: The traffic's speed cap for the timing of others [m/s] (the fastest desired speed of the traffic).
OTHER_MAX_SPEED_M_S = 11.5


def corridor_hits(path: np.ndarray, reach_m: float, centres: np.ndarray, yaws: np.ndarray, half_l: float,
                  half_w: float) -> np.ndarray:
    """(K, M): whether path point m lies within ``reach_m`` of the ego footprint at pose k."""
    d = obb.point_distance(path[None, :, :], centres[:, None, :], yaws[:, None], np.full((len(yaws), 1), half_l),
                           np.full((len(yaws), 1), half_w))
    return d < reach_m


def _zone(hit: np.ndarray, dist: np.ndarray, cap: float) -> tuple[float, float] | None:
    """First contiguous stretch of ``dist`` where ``hit``: (start, end), the end at most ``cap`` beyond."""
    if not hit.any():
        return None
    k0 = int(np.argmax(hit))
    rest = hit[k0:]
    k1 = k0 + (int(np.argmin(rest)) - 1 if not rest.all() else len(rest) - 1)
    return float(dist[k0]), float(min(dist[k1], dist[k0] + cap))


def _other_times(speed: float, d_in: float, d_out: float, path_end: float, accel: float) -> tuple[float, float]:
    """(enter, leave) [s] of another vehicle whose centre must cover ``d_in`` to touch the zone and
    ``d_out`` to leave it: entering as if accelerating from its speed, leaving at its speed."""
    if d_in <= 0.0:
        t_in = 0.0
    else:
        v_top = max(OTHER_MAX_SPEED_M_S, speed)
        t_acc = max(v_top - speed, 0.0) / accel
        d_acc = speed * t_acc + 0.5 * accel * t_acc ** 2
        if d_in <= d_acc:
            t_in = (-speed + np.sqrt(speed ** 2 + 2.0 * accel * d_in)) / accel
        else:
            t_in = t_acc + (d_in - d_acc) / v_top
    if d_out > path_end + 1e-6 or speed < 0.3:
        return float(t_in), np.inf  # it stops in the zone (its way ends there) or may stand there a while
    return float(t_in), float(d_out / speed)


def yield_limit(centres: np.ndarray, yaws: np.ndarray, dist: np.ndarray, v_cap: np.ndarray, ego_speed: float,
                ego_half_l: float, ego_half_w: float, obstacles: list[Obstacle], cfg: ExpertConfig) -> ObstacleLimit:
    """The limit from yielding to vehicles with a known way ahead (see the module docstring).

    ``centres``, ``yaws``, ``dist``: the ego's footprint poses along its route ahead and their distances
    from where the ego is [m]; ``v_cap``: the speed the route allows at each [m/s]."""
    if not len(dist):
        return NO_LIMIT
    times = arrival_times(dist, ego_speed, cfg.arrival_accel_m_s2, v_cap)
    best = NO_LIMIT
    lo = centres.min(axis=0) - 10.0
    hi = centres.max(axis=0) + 10.0
    for ob in obstacles:
        if ob.kind != CollisionClass.VEHICLE or len(ob.path) < 2:
            continue
        path = np.asarray(ob.path, float)
        if np.any(path.max(axis=0) < lo) or np.any(path.min(axis=0) > hi):
            continue
        hit = corridor_hits(path, ob.width / 2.0 + cfg.conflict_margin_m, centres, yaws, ego_half_l, ego_half_w)
        ego_zone = _zone(hit.any(axis=1), dist, cfg.conflict_zone_cap_m)
        if ego_zone is None:
            continue
        if hit[:, 0].any():
            k = int(np.argmax(hit[:, 0]))
            if np.cos(ob.yaw - yaws[k]) > np.cos(np.radians(cfg.crossing_angle_deg)):
                continue  # on our route already and going our way: a leader to follow (or a follower)
        seg = np.diff(path, axis=0)
        along = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
        other_zone = _zone(hit.any(axis=0), along, cfg.conflict_zone_cap_m)
        d_in, d_out = ego_zone
        if hit[0].any():
            continue  # the ego's footprint is in its way already (or it comes from behind): it waits for us
        half = ob.length / 2.0
        o_in, o_out = other_zone[0] - half, other_zone[1] + half
        speed = float(np.hypot(*ob.velocity))
        x_in, x_out = _other_times(speed, o_in, o_out, float(along[-1]) + half, cfg.other_accel_m_s2)
        e_in = float(np.interp(d_in, dist, times))
        e_out = float(np.interp(d_out, dist, times))
        m = cfg.conflict_time_margin_s
        if not (e_in < x_out + m and x_in < e_out + m):
            continue  # one of us is through before the other comes
        if ego_speed ** 2 / (2.0 * d_in) > cfg.max_gate_decel_m_s2:
            continue  # cannot stop outside its way any more: go on, it waits for us
        room = max(d_in - cfg.yield_gap_m, 0.0)
        v = float(np.sqrt(2.0 * cfg.comfort_decel_m_s2 * room))
        need = ego_speed ** 2 / (2.0 * max(room, 0.5 * d_in))
        if v < best.speed_m_s:
            best = ObstacleLimit(v, max(need, best.required_decel_m_s2), d_in, ob)
    return best
