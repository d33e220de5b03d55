"""Longitudinal control: the speed the route's curves allow, and a PI speed controller that turns a
target speed into throttle and brake for a given vehicle."""

from __future__ import annotations

import numpy as np

from vtg_gym.geometry import wrap_angle
from vtg_gym.routing.route import Route
from vtg_gym.vehicles.spec import VehicleSpec


def route_curvature(route: Route, window_m: float) -> np.ndarray:
    """Unsigned curvature [1/m] at every route point: the heading change over ``window_m`` of arc
    length centred on the point, divided by that arc length."""
    half = window_m / 2.0
    lo = np.searchsorted(route.s, route.s - half)
    hi = np.minimum(np.searchsorted(route.s, route.s + half), len(route.s) - 1)
    dyaw = np.abs(wrap_angle(route.yaw[hi] - route.yaw[lo]))
    ds = np.maximum(route.s[hi] - route.s[lo], 1e-3)
    return dyaw / ds


def curve_speed_limit(route: Route, curvature: np.ndarray, s_m: float, back_m: float, preview_m: float,
                      max_lateral_accel: float, min_speed: float, decel: float) -> float:
    """The highest speed [m/s] at ``s_m`` from which every curve in ``[s - back, s + preview]`` can be
    reached at ``sqrt(a_lat / curvature)`` (not below ``min_speed``) by braking at ``decel``."""
    lo = int(np.searchsorted(route.s, s_m - back_m))
    hi = int(np.searchsorted(route.s, s_m + preview_m))
    if hi <= lo:
        return np.inf
    k = curvature[lo:hi]
    v_curve = np.maximum(np.sqrt(max_lateral_accel / np.maximum(k, 1e-6)), min_speed)
    dist = np.maximum(route.s[lo:hi] - s_m, 0.0)
    return float(np.min(np.sqrt(v_curve ** 2 + 2.0 * decel * dist)))


class SpeedController:
    """PI control of speed through a desired acceleration, mapped onto the vehicle's actuators.

    The env's vehicles accelerate at about ``throttle * max_accel`` and brake at about
    ``brake * max_brake + coast_decel`` (see ``vtg_gym.vehicles.vehicle``), so throttle and brake are the
    desired acceleration divided by those limits: the same gains then serve the car and the motorcycle.
    """

    def __init__(self, spec: VehicleSpec, kp: float, ki: float, integral_limit: float):
        self.spec, self.kp, self.ki, self.integral_limit = spec, kp, ki, integral_limit
        self.integral = 0.0

    def reset(self) -> None:
        self.integral = 0.0

    def control(self, target_m_s: float, speed_m_s: float, dt: float, min_decel: float = 0.0) -> tuple[float, float]:
        """(throttle, brake) to go from ``speed`` towards ``target``. ``min_decel`` [m/s^2] forces at least
        that much braking (an obstacle that needs more than comfortable braking)."""
        spec = self.spec
        if target_m_s < 0.3 and speed_m_s < 1.0:  # stand still
            self.integral = 0.0
            return 0.0, 1.0
        err = target_m_s - speed_m_s
        accel = self.kp * err + self.ki * self.integral
        saturated = accel > spec.max_accel_m_s2 or accel < -spec.max_brake_m_s2
        if not saturated or accel * err < 0:  # conditional integration: no wind-up while saturated
            self.integral = float(np.clip(self.integral + err * dt, -self.integral_limit, self.integral_limit))
        if min_decel > 0:
            accel = min(accel, -min_decel)
        accel = float(np.clip(accel, -spec.max_brake_m_s2 - spec.coast_decel_m_s2, spec.max_accel_m_s2))
        if accel >= -spec.coast_decel_m_s2:
            return float(np.clip((accel + spec.coast_decel_m_s2) / spec.max_accel_m_s2, 0.0, 1.0)), 0.0
        return 0.0, float(np.clip((-accel - spec.coast_decel_m_s2) / spec.max_brake_m_s2, 0.0, 1.0))
