"""Tracking a planned trajectory: pure pursuit for steering and a PID for speed, tuned per vehicle.

The paper drives VTGNet's trajectory "with two PID controllers for the test vehicles (car /
motorcycle)": the network is the same for both, only the tracker knows the platform. Here the tracker
reads the vehicle's geometry (wheelbase, maximum steering angle) from its spec and its gains from
``TRACKER_GAINS``.

A trajectory is 22 points (x right [m], y forward [m], v [m/s]) in the body frame at the current step,
``dt_s`` apart (2 control steps at 15 Hz), as VTGNet predicts them. Its origin is the vehicle origin
(the centre of the wheelbase on the ground).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vtg_gym.vehicles.spec import VehicleSpec

TRAJECTORY_DT_S = 2.0 / 15.0


@dataclass(frozen=True)
class TrackerGains:
    """Gains of the trajectory tracker for one vehicle.

    lookahead_min_m, lookahead_gain_s, lookahead_max_m: pure-pursuit look-ahead along the trajectory,
        ``clip(min + gain * speed, min, max)`` [m, s, m].
    speed_preview_s: the target speed is the trajectory's speed this far ahead [s].
    kp, ki, kd: PID on the speed error, throttle per m/s [1/(m/s)], per m [1/m], per m/s^2 [s/m].
    integral_limit: clamp of the integrated speed error [m].
    brake_gain: brake per unit of negative PID output [-].
    stop_speed_m_s: below this target and measured speed the vehicle holds the brake [m/s].
    """

    lookahead_min_m: float = 4.5
    lookahead_gain_s: float = 0.5
    lookahead_max_m: float = 12.0
    speed_preview_s: float = 0.6
    kp: float = 0.45
    ki: float = 0.08
    kd: float = 0.02
    integral_limit: float = 6.0
    brake_gain: float = 0.6
    stop_speed_m_s: float = 0.4


#: Gains per vehicle name. The motorcycle accelerates harder and is shorter: softer speed gains and a
#: shorter look-ahead.
TRACKER_GAINS: dict[str, TrackerGains] = {
    "car": TrackerGains(),
    "motorcycle": TrackerGains(lookahead_min_m=3.5, lookahead_gain_s=0.45, lookahead_max_m=10.0, kp=0.3, ki=0.05),
}


def gains_for(spec: VehicleSpec) -> TrackerGains:
    if spec.name not in TRACKER_GAINS:
        raise ValueError(f"no tracker gains for vehicle {spec.name!r}; known vehicles are {sorted(TRACKER_GAINS)}")
    return TRACKER_GAINS[spec.name]


class TrajectoryTracker:
    """``act(trajectory[22, 3], speed) -> [steer, throttle, brake]`` once per control step."""

    def __init__(self, spec: VehicleSpec, gains: TrackerGains | None = None, dt_s: float = 1.0 / 15.0):
        self.spec = spec
        self.gains = gains or gains_for(spec)
        self.dt_s = dt_s
        self.reset()

    def reset(self) -> None:
        self._integral = 0.0
        self._last_error: float | None = None

    def steer(self, trajectory: np.ndarray, speed: float) -> float:
        """Pure pursuit from the rear axle towards the trajectory point one look-ahead away."""
        g, spec = self.gains, self.spec
        pts = np.vstack([[0.0, 0.0], np.asarray(trajectory, dtype=float)[:, :2]])
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        look = float(np.clip(g.lookahead_min_m + g.lookahead_gain_s * max(speed, 0.0), g.lookahead_min_m,
                             g.lookahead_max_m))
        if s[-1] < 0.5:  # the plan is to stand still: keep the wheels straight
            return 0.0
        look = min(look, s[-1])
        x_right = float(np.interp(look, s, pts[:, 0]))
        y_fwd = float(np.interp(look, s, pts[:, 1])) + spec.wheelbase_m / 2  # from the rear axle
        dist = math.hypot(x_right, y_fwd)
        if dist < 1e-3:
            return 0.0
        alpha = math.atan2(-x_right, y_fwd)  # left positive, like the env's steering
        delta = math.atan2(2.0 * spec.wheelbase_m * math.sin(alpha), dist)
        return float(np.clip(delta / spec.max_steer_rad, -1.0, 1.0))

    def target_speed(self, trajectory: np.ndarray) -> float:
        t = TRAJECTORY_DT_S * np.arange(1, len(trajectory) + 1)
        return float(np.interp(self.gains.speed_preview_s, t, np.asarray(trajectory, dtype=float)[:, 2]))

    def act(self, trajectory: np.ndarray, speed: float) -> np.ndarray:
        g = self.gains
        target = max(self.target_speed(trajectory), 0.0)
        steer = self.steer(trajectory, speed)
        if target < g.stop_speed_m_s and speed < g.stop_speed_m_s + 0.5:
            self._integral = 0.0
            self._last_error = None
            return np.array([steer, 0.0, 1.0], dtype=np.float32)
        error = target - speed
        self._integral = float(np.clip(self._integral + error * self.dt_s, -g.integral_limit, g.integral_limit))
        deriv = 0.0 if self._last_error is None else (error - self._last_error) / self.dt_s
        self._last_error = error
        u = g.kp * error + g.ki * self._integral + g.kd * deriv
        throttle = float(np.clip(u, 0.0, 1.0))
        brake = float(np.clip(-u * g.brake_gain, 0.0, 1.0)) if u < -0.05 else 0.0
        return np.array([steer, throttle, brake], dtype=np.float32)
