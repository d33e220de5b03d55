"""Swept footprints: where the ego's body will be, where the others' will be, and where they meet.

* ``route_poses``: the ego's footprint centred on the route's centre line, every route point ahead.
* ``rollout``: the ego's *intended* path from where it actually is, a kinematic bicycle driven by the
  expert's own pure-pursuit law back onto the route: after a perturbation, or half-way round a turn,
  this is where the body goes, not the straight line along its heading.
* ``predict`` (from ``vtg_gym.traffic.prediction``): another road user's footprint centres and headings
  at given times.
* ``first_hit``: the first of a sequence of ego poses whose footprint (grown by a margin) overlaps a
  road user's footprint at the time the ego gets there.
"""

from __future__ import annotations

import math

import numpy as np

from vtg_gym.expert.lateral import lookahead_distance, point_at
from vtg_gym.geometry import pure_pursuit
from vtg_gym.routing.route import Route
from vtg_gym.traffic import obb
from vtg_gym.traffic.base import Obstacle
from vtg_gym.traffic.prediction import predict

__all__ = ["ego_size", "route_poses", "pursue", "rollout", "predict", "within_reach", "first_hit", "arrival_times"]


def ego_size(spec) -> tuple[float, float]:
    """Length and width [m] of the ego's body with its wheels (the motorcycle's tyres stick out)."""
    return obb.vehicle_footprint(spec)


def route_poses(route: Route, s_centre: float, length_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres (K, 2), headings (K,) and distances ahead of ``s_centre`` (K,) [m] of the ego centred on
    the route at every route point in ``[s_centre, s_centre + length_m]``."""
    lo = int(np.searchsorted(route.s, s_centre))
    hi = int(np.searchsorted(route.s, s_centre + length_m, side="right"))
    lo = min(lo, len(route.s) - 1)
    hi = max(hi, lo + 1)
    return route.xy[lo:hi], route.yaw[lo:hi], route.s[lo:hi] - s_centre


def pursue(route: Route, rear_xy: np.ndarray, yaw: float, s_rear: float, step_m: np.ndarray,
           lookahead_m: np.ndarray, wheelbase_m: float, max_steer_rad: float) -> tuple[np.ndarray, np.ndarray]:
    """A kinematic bicycle steered by pure pursuit back onto the route: from the rear axle at
    ``rear_xy``/``yaw`` (route progress ``s_rear``), step ``k`` travels ``step_m[k]`` [m] on the exact arc
    that steers at the point ``lookahead_m[k]`` ahead on the route (the steering angle clipped to
    ``max_steer_rad``). Returns footprint centres (K+1, 2) (the centre of the wheelbase) and headings
    (K+1,), the first pose being where the ego is."""
    x, y = float(rear_xy[0]), float(rear_xy[1])
    yaw = float(yaw)
    steps = len(step_m)
    centres, yaws = np.empty((steps + 1, 2)), np.empty(steps + 1)
    half = wheelbase_m / 2.0
    for k in range(steps + 1):
        c, s = math.cos(yaw), math.sin(yaw)
        centres[k, 0], centres[k, 1], yaws[k] = x + c * half, y + s * half, yaw
        if k == steps:
            break
        ds = float(step_m[k])
        if ds <= 0.0:
            continue
        tx, ty = point_at(route, s_rear + float(lookahead_m[k]))
        rx, ry = tx - x, ty - y
        fx, fy = c * rx + s * ry, -s * rx + c * ry  # the target in the vehicle frame
        alpha = math.atan2(fy, fx)
        delta = pure_pursuit(alpha, max(math.hypot(fx, fy), 1e-3), wheelbase_m)
        delta = min(max(delta, -max_steer_rad), max_steer_rad)
        kappa = math.tan(delta) / wheelbase_m
        if abs(kappa) < 1e-6:  # the exact arc of length ds at curvature kappa
            x, y = x + ds * c, y + ds * s
        else:
            new = yaw + kappa * ds
            x, y = x + (math.sin(new) - s) / kappa, y + (c - math.cos(new)) / kappa
            yaw = new
        # progress along the route: the step projected on the route's heading there
        s_rear += ds * max(math.cos(yaw - float(route.yaw[route.index_at(s_rear)])), 0.0)
    return centres, yaws


def rollout(route: Route, rear_xy: np.ndarray, yaw: float, s_rear: float, speed: float, wheelbase_m: float,
            max_steer_rad: float, lookahead: tuple[float, float, float], length_m: float,
            steps: int = 12) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ego's intended path: ``steps`` poses over ``length_m`` of travel of a kinematic bicycle that
    steers by pure pursuit at the look-ahead of ``speed`` (``lookahead`` = min, gain, max as in
    ``ExpertConfig``). Returns footprint centres (K, 2), headings (K,) and distances travelled (K,),
    the first pose being where the ego is."""
    ds = length_m / steps
    ld = lookahead_distance(speed, *lookahead)
    centres, yaws = pursue(route, rear_xy, yaw, s_rear, np.full(steps, ds), np.full(steps, ld), wheelbase_m,
                           max_steer_rad)
    return centres, yaws, np.arange(steps + 1) * ds


def arrival_times(dist: np.ndarray, speed: float, accel_m_s2: float, v_max: np.ndarray | float) -> np.ndarray:
    """When [s] the ego reaches each distance ahead (increasing ``dist``), going from ``speed`` at
    ``accel_m_s2`` up to ``v_max`` (a number or one per distance: curves, cruise)."""
    dist = np.asarray(dist, float)
    v_cap = np.broadcast_to(np.asarray(v_max, float), dist.shape)
    v = np.minimum(np.sqrt(speed ** 2 + 2.0 * accel_m_s2 * np.maximum(dist, 0.0)), v_cap)
    v = np.maximum(v, 0.3)
    seg = np.diff(dist, prepend=0.0)
    v_mid = 0.5 * (v + np.concatenate([[max(speed, 0.3)], v[:-1]]))
    return np.cumsum(seg / np.maximum(v_mid, 0.3))


def within_reach(obstacles: list[Obstacle], lo: np.ndarray, hi: np.ndarray, horizon_s: float) -> list[Obstacle]:
    """The road users that can come into the box ``lo``..``hi`` (corners, grown by their size) within
    ``horizon_s`` at their speed."""
    if not obstacles:
        return []
    pos = np.array([ob.position for ob in obstacles], float)
    reach = np.array([math.hypot(*ob.velocity) * horizon_s + 0.5 * math.hypot(ob.length, ob.width)
                      for ob in obstacles])[:, None]
    ok = np.all((pos > lo[None, :] - reach) & (pos < hi[None, :] + reach), axis=1)
    return [ob for ob, keep in zip(obstacles, ok) if keep]


def first_hit(centres: np.ndarray, yaws: np.ndarray, half_l: float, half_w: float, obstacles: list[Obstacle],
              times: np.ndarray, time_margin_s: float = 0.0) -> tuple[int, Obstacle | None]:
    """The index of the first pose whose footprint (half sizes ``half_l`` x ``half_w``, margins
    included) overlaps a road user at ``times`` (or ``time_margin_s`` earlier), and that road user;
    (-1, None) if none does."""
    k_best, hit_ob = -1, None
    if not len(obstacles) or not len(centres):
        return k_best, hit_ob
    grow = float(np.hypot(half_l, half_w))
    candidates = within_reach(obstacles, centres.min(axis=0) - grow, centres.max(axis=0) + grow,
                      float(times[-1]) if len(times) else 0.0)
    n = len(yaws)
    hl, hw = np.full(n, half_l), np.full(n, half_w)
    for ob in candidates:
        speed = float(np.hypot(*ob.velocity))
        hit = np.zeros(n, dtype=bool)
        for shift in ((0.0,) if time_margin_s <= 0 or speed < 0.3 else (0.0, -time_margin_s)):
            oc, oy = predict(ob, np.maximum(times + shift, 0.0))
            hit |= obb.overlap(centres, yaws, hl, hw, oc, oy, np.full(n, ob.length / 2), np.full(n, ob.width / 2))
        if hit.any():
            k = int(np.argmax(hit))
            if k_best < 0 or k < k_best:
                k_best, hit_ob = k, ob
    return k_best, hit_ob
