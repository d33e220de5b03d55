"""Tracking a planned trajectory: pure pursuit for steering and a PI speed controller, tuned per vehicle.

The paper drives VTGNet's trajectory "with two PID controllers for the test vehicles (car /
motorcycle)": the network is the same for both, only the tracker knows the platform. Here the tracker
reads the vehicle's geometry and actuator limits (wheelbase, maximum steering angle, acceleration and
braking) from its spec and its gains from ``TRACKER_GAINS``.

* Steering: pure pursuit from the rear axle towards the plan's point one look-ahead away, plus
  yaw-rate damping (the steering angle is pushed further by ``yaw_damping`` times its difference from
  the angle the measured yaw rate implies), which keeps the short motorcycle from fishtailing.
* Speed: the target is the plan's speed ``speed_preview_s`` ahead, never above ``max_speed_m_s``
  (the speed the training data never exceeded: a network that extrapolates its own speed is not
  followed past it). A PI controller turns the speed error into a desired acceleration, mapped onto
  the vehicle's throttle and brake through its acceleration limits (``vtg_gym.expert.longitudinal.
  SpeedController``, the expert's own), so the same gains serve the car and the motorcycle.
* Stopping: where the plan comes to a stop (its speed falls below ``stop_speed_m_s``), the tracker
  brakes at least hard enough to stand still there, ``v^2 / (2 d)``: a plan is a place to stop, not only
  a speed, and a speed loop alone lags behind a sudden stop (a pedestrian stepping out).
* Slowing (``profile_decel_min_m_s2``, off unless set): the same for every slower point of the plan,
  ``(v^2 - v_i^2) / (2 s_i)``, to be at the plan's speed where the plan says, not only its stops.
* Committing (``commit_stop_end_speed_m_s``, off unless set): a plan that ends nearly at rest is driven
  as a stop, braking at ``commit_stop_decel_m_s2`` at least (a learned plan hedges its stops).
* Bends (``max_lateral_accel_m_s2``, off unless set): the target never exceeds the speed from which
  every bend of the plan's own path can be taken at ``sqrt(a_lat / curvature)`` by braking at
  ``curve_decel_m_s2`` before it, the expert's rule for the route's curves applied to the plan.
* Turns (``turn_max_speed_m_s``, off unless set): under a left or right command the target never
  exceeds this speed (the driver passes ``turning``; the tracker sees no route).
* Scaling (``speed_scale``, 1 unless set): every speed of the plan times this factor, before all of
  the above.

A trajectory is 22 points (x right [m], y forward [m], v [m/s]) in the body frame at the current step,
``POINT_DT_S`` apart (2 control steps at 15 Hz), as VTGNet predicts them. Its origin is the
vehicle origin (the centre of the wheelbase on the ground).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from agents.trajectory.spec import CONTROL_HZ, FUTURE_POINTS, POINT_DT_S
from vtg_gym.expert.lateral import lookahead_distance
from vtg_gym.expert.longitudinal import SpeedController
from vtg_gym.geometry import pure_pursuit
from vtg_gym.vehicles.spec import CAR, MOTORCYCLE, VehicleSpec


def point_times(n: int) -> np.ndarray:
    """The times [s] of a plan's ``n`` points after its origin: ``POINT_DT_S``, 2 ``POINT_DT_S``, ..."""
    return POINT_DT_S * np.arange(1, n + 1)


@dataclass(frozen=True)
class TrackerGains:
    """Gains of the trajectory tracker for one vehicle.

    lookahead_min_m, lookahead_gain_s, lookahead_max_m: pure-pursuit look-ahead along the trajectory
        from the rear axle, ``clip(min + gain * speed, min, max)`` [m, s, m]. With the released VTGNet
        (stops 48-49, ``experiments/results/speed_tracking/``) a gain of 0.3 for both vehicles tied over
        the 20-episode grid (78 of 120 against 77) and 0.6 lost; on Table IV's 60 episodes a task, 0.3
        tied on the car (7 better, 7 worse) and drove the motorcycle better (22 / 9), as on the grid
        (car 4 / 5, motorcycle 4 / 2): the motorcycle's gain is 0.3 since stop 49 (0.35 before).
    yaw_damping: steering correction per radian of difference between the pure-pursuit angle and the
        angle the measured yaw rate implies [-] (0: none).
    speed_preview_s: the target speed is the trajectory's speed this far ahead [s]. With the released
        VTGNet on the grid's Dynamic tasks 0.8 s tied with 0.4 and 0.2 s lost (stop 48,
        ``experiments/results/speed_tracking/``).
    pull_away_speed_m_s, pull_away_preview_s: below this speed the target is read this far ahead
        instead: a learned plan from rest hedges between waiting and going, and its first points are
        too slow to overcome standstill, while it does say where it means to be in a second (the
        inertia problem; the CIL agent likewise adds throttle when stopped and the model wants to move)
        [m/s, s].
    max_speed_m_s: the target speed never exceeds this [m/s] (40 km/h: the data's cruise speed).
    kp_per_s, ki_per_s2: PI gains of the speed controller, desired acceleration per m/s of error
        [1/s] and per m of integrated error [1/s^2].
    integral_limit_m: clamp of the integrated speed error [m].
    stop_speed_m_s: a target below this is a stop: the vehicle brakes to a standstill and holds [m/s].
    plan_origin_m: where the plan's origin lies ahead of this vehicle's origin [m]. A network trained on
        one vehicle's camera plans from where that vehicle's origin would be behind the camera; on a
        vehicle whose camera sits elsewhere the plan is shifted by the difference of the mounts.
    profile_decel_min_m_s2: brake for the plan's speed profile: where reaching a slower plan point at its
        planned speed, ``(v^2 - v_i^2) / (2 s_i)`` over the distance ``s_i`` to it, needs more
        deceleration than this, the tracker brakes at least that hard (inf: off; only the plan's stop
        and its speed ``speed_preview_s`` ahead are followed) [m/s^2].
    slowdown_decel_min_m_s2: follow the plan's slowdown at the rate it plans from now: where its mean
        deceleration from the current speed to a point at least ``slowdown_from_s`` ahead,
        ``(v - v_i) / t_i``, exceeds this, the tracker brakes at least at that rate while faster than
        ``pull_away_speed_m_s`` (inf: off). A learned plan starts at about the current speed and puts its
        slowdown late; followed ``speed_preview_s`` ahead, each next plan starts again from the speed the
        vehicle kept, so it slows far less than every plan asks: the motorcycle hit the vehicles it
        followed at 7.4 m/s where its plans had slowed to 4.7 (``experiments/results/speed_tracking``).
        Unlike ``profile_decel_min_m_s2``, whose distance to the first points is a few decimetres, this
        rate is not set off by a first point a little below the current speed. At 1.0 it drove 59 of the
        20-episode grid's 120 against 77: the network plans worse when driven slower than it planned
        (its turns cut deeper, more walkers met) [m/s^2].
    slowdown_from_s: the nearest plan point that rate is read to [s].
    urgent_slowdown_m_s: act at once on a plan that slows: where its slowest point is more than this
        below the current speed, that point's speed is the target now, not where the plan reaches it
        (inf: off). A learned plan that sees a walker step out hedges: its slowest point drops to
        about 7.6 m/s at 10 m/s where the expert's stops (``experiments.reaction_time``) [m/s].
    commit_stop_end_speed_m_s: treat a hedged stop as a stop: where the plan's last point (3 s ahead) is
        slower than this while the vehicle moves faster than ``pull_away_speed_m_s``, the tracker brakes
        towards a standstill at ``commit_stop_decel_m_s2`` at least (0: off). Followed as
        planned, a plan that ends at 2 m/s brakes gently; offline, the released VTGNet's plan ends
        below 2 m/s in 49.8% of the moving samples where the expert's stops, and in 2.9% of those where
        it drives on (``experiments.stop_response --plan-stop-speed 2``) [m/s].
    commit_stop_decel_m_s2: the least deceleration of such a committed stop [m/s^2].
    max_lateral_accel_m_s2: limit the target speed in the plan's bends to ``sqrt(a_lat / curvature)``
        (inf: off; the expert drives the route's curves at 2.0). The released VTGNet takes left turns
        at a median 7.6 m/s where the expert takes them at 5.7 (TrainingConditions-Empty and the other
        Empty tasks, ``experiments.failure_place``), and half its failures there come in the 3 s after
        a turn [m/s^2].
    curve_window_m: the plan's curvature is its heading change over this much of its path [m].
    curve_decel_m_s2: the braking that reaches a bend's speed from the current one [m/s^2].
    min_curve_speed_m_s: no bend limits the target below this [m/s].
    turn_max_speed_m_s: under a turn command (left or right: from 20 m before the junction to the end
        of its connector) the target never exceeds this (inf: off). The expert drives those parts at
        a median 5.7 m/s, the released VTGNet its left turns at 7.6 (``experiments.failure_place``) [m/s].
    speed_scale: every speed of the plan is multiplied by this before it is tracked, in (0, 1] (1: as
        planned). Unlike a lower ``max_speed_m_s``, which clips a hedged slowdown from cruise away, it
        keeps each slowdown in proportion, and the stops where they are (a stop scaled is still one).
        Measured (stop 47, ``experiments/results/speed_tracking/``): 0.72 drove at a median 1.7 m/s and
        timed out in 24 of 25 episodes; the plan's speed follows the past motion, so a scaled plan
        shrinks towards rest step by step.
    """

    lookahead_min_m: float = 3.0
    lookahead_gain_s: float = 0.45
    lookahead_max_m: float = 9.0
    yaw_damping: float = 1.25
    speed_preview_s: float = 0.4
    pull_away_speed_m_s: float = 2.0
    pull_away_preview_s: float = 1.0
    max_speed_m_s: float = 40.0 / 3.6
    kp_per_s: float = 2.5
    ki_per_s2: float = 0.15
    integral_limit_m: float = 4.0
    stop_speed_m_s: float = 0.3
    plan_origin_m: float = 0.0
    profile_decel_min_m_s2: float = math.inf
    slowdown_decel_min_m_s2: float = math.inf
    slowdown_from_s: float = 1.0
    urgent_slowdown_m_s: float = math.inf
    commit_stop_end_speed_m_s: float = 0.0
    commit_stop_decel_m_s2: float = 4.0
    max_lateral_accel_m_s2: float = math.inf
    curve_window_m: float = 3.0
    curve_decel_m_s2: float = 2.5
    min_curve_speed_m_s: float = 12.0 / 3.6
    turn_max_speed_m_s: float = math.inf
    speed_scale: float = 1.0

    def __post_init__(self) -> None:
        if not self.profile_decel_min_m_s2 >= 0:
            raise ValueError(f"profile_decel_min_m_s2 must be >= 0 (inf: off), got {self.profile_decel_min_m_s2}")
        if not self.slowdown_decel_min_m_s2 >= 0:
            raise ValueError(f"slowdown_decel_min_m_s2 must be >= 0 (inf: off), got {self.slowdown_decel_min_m_s2}")
        if not 0 < self.slowdown_from_s <= POINT_DT_S * FUTURE_POINTS:
            raise ValueError(f"slowdown_from_s must be in (0, {POINT_DT_S * FUTURE_POINTS:.2f}] s (the plan's "
                             f"horizon), got {self.slowdown_from_s}")
        if not self.urgent_slowdown_m_s > 0:
            raise ValueError(f"urgent_slowdown_m_s must be > 0 (inf: off), got {self.urgent_slowdown_m_s}")
        if not 0 <= self.commit_stop_end_speed_m_s < math.inf:
            raise ValueError(f"commit_stop_end_speed_m_s must be >= 0 and finite (0: off), got {self.commit_stop_end_speed_m_s}")
        if not 0 < self.commit_stop_decel_m_s2 < math.inf:
            raise ValueError(f"commit_stop_decel_m_s2 must be > 0 and finite, got {self.commit_stop_decel_m_s2}")
        if not self.max_lateral_accel_m_s2 > 0:
            raise ValueError(f"max_lateral_accel_m_s2 must be > 0 (inf: off), got {self.max_lateral_accel_m_s2}")
        for name in ("curve_window_m", "curve_decel_m_s2"):
            if not 0 < getattr(self, name) < math.inf:
                raise ValueError(f"{name} must be > 0 and finite, got {getattr(self, name)}")
        if not 0 <= self.min_curve_speed_m_s < math.inf:
            raise ValueError(f"min_curve_speed_m_s must be >= 0 and finite, got {self.min_curve_speed_m_s}")
        if not self.turn_max_speed_m_s > 0:
            raise ValueError(f"turn_max_speed_m_s must be > 0 (inf: off), got {self.turn_max_speed_m_s}")
        if not 0 < self.speed_scale <= 1:
            raise ValueError(f"speed_scale must be in (0, 1] (1: the plan's speeds), got {self.speed_scale}")

    def commits_stop(self, trajectory: np.ndarray, speed: float) -> bool:
        """Whether a plan ending slower than ``commit_stop_end_speed_m_s`` is driven as a stop at ``speed`` [m/s]."""
        return bool(self.commit_stop_end_speed_m_s and speed > self.pull_away_speed_m_s
                    and float(np.asarray(trajectory)[-1, 2]) < self.commit_stop_end_speed_m_s)


#: Gains per vehicle name (geometry and actuator limits come from the vehicle spec). The car uses the
#: expert's own look-ahead and damping. Tracking a plan that starts at the vehicle is pursuit of a
#: pursuit, slower back to the lane than the expert's pursuit of the route; the short motorcycle needs
#: that sooner after a perturbation: a shorter look-ahead and more damping (the expert's own gains
#: left it 1.5 m off its lane and into a kerb-side lamp in 2 of 20 NewVehicle-Empty episodes).
#: The learned planners train on the car's camera; the motorcycle's camera sits nearer its origin.
TRACKER_GAINS: dict[str, TrackerGains] = {
    "car": TrackerGains(),
    "motorcycle": TrackerGains(lookahead_min_m=2.5, lookahead_gain_s=0.3, lookahead_max_m=7.0, yaw_damping=1.5,
                               plan_origin_m=MOTORCYCLE.camera.forward_m - CAR.camera.forward_m),
}


def gains_for(spec: VehicleSpec, overrides: dict[str, float] | None = None) -> TrackerGains:
    """The tracker gains for ``spec``'s vehicle, with ``overrides`` (TrackerGains field -> value) on top."""
    if spec.name not in TRACKER_GAINS:
        raise ValueError(f"no tracker gains for vehicle {spec.name!r}; known vehicles are {sorted(TRACKER_GAINS)}")
    gains = TRACKER_GAINS[spec.name]
    if overrides:
        known = {f.name for f in dataclasses.fields(TrackerGains)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise ValueError(f"unknown tracker gains {unknown}; TrackerGains has {sorted(known)}")
        gains = dataclasses.replace(gains, **{k: float(v) for k, v in overrides.items()})
    return gains


def distance_along(trajectory: np.ndarray) -> np.ndarray:
    """Distance [m] along the plan from its origin to each of its points."""
    pts = np.vstack([[0.0, 0.0], np.asarray(trajectory, dtype=float)[:, :2]])
    return np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))


class YawRate:
    """The yaw rate [rad/s] from successive headings (the odometry's yaw), one per control step."""

    def __init__(self, dt_s: float):
        self.dt_s = dt_s
        self._last: float | None = None

    def reset(self) -> None:
        self._last = None

    def update(self, yaw: float) -> float:
        rate = 0.0 if self._last is None else math.remainder(yaw - self._last, 2 * math.pi) / self.dt_s
        self._last = float(yaw)
        return rate


class TrajectoryTracker:
    """``act(trajectory[22, 3], speed, yaw_rate) -> [steer, throttle, brake]`` once per control step."""

    def __init__(self, spec: VehicleSpec, gains: TrackerGains | None = None, dt_s: float = 1.0 / CONTROL_HZ):
        self.spec = spec
        self.gains = gains or gains_for(spec)
        self.dt_s = dt_s
        self.reset()

    def reset(self) -> None:
        g = self.gains
        self.speed = SpeedController(self.spec, g.kp_per_s, g.ki_per_s2, g.integral_limit_m)
        self._last_steer = 0.0

    def steer(self, trajectory: np.ndarray, speed: float, yaw_rate: float = 0.0) -> float:
        """Pure pursuit from the rear axle towards the trajectory point one look-ahead away, damped by
        the measured yaw rate [rad/s, left positive]."""
        g, spec = self.gains, self.spec
        # The plan from its own origin, in this vehicle's frame: ``plan_origin_m`` ahead of the vehicle's.
        origin = g.plan_origin_m
        pts = np.vstack([[0.0, 0.0], np.asarray(trajectory, dtype=float)[:, :2]]) + [0.0, origin]
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        if s[-1] < 0.5:  # the plan is to stand still: leave the wheels where they are (mid-turn too)
            return self._last_steer
        look = lookahead_distance(speed, g.lookahead_min_m, g.lookahead_gain_s, g.lookahead_max_m)
        # The look-ahead is measured from the rear axle; the plan starts at the wheelbase centre, shifted
        # by its origin (a plan that starts behind the vehicle is not driven back along first).
        along = look - spec.wheelbase_m / 2 - origin
        if along > s[-1]:  # a short plan: extend it straight along its last heading
            d = pts[-1] - pts[-2] if len(pts) > 1 else np.array([0.0, 1.0])
            n = float(np.hypot(*d))
            tip = pts[-1] + (along - s[-1]) * (d / n if n > 1e-6 else np.array([0.0, 1.0]))
        else:
            tip = np.array([np.interp(along, s, pts[:, 0]), np.interp(along, s, pts[:, 1])])
        x_right, y_fwd = float(tip[0]), float(tip[1]) + spec.wheelbase_m / 2
        dist = math.hypot(x_right, y_fwd)
        if dist < 1e-3:
            return self._last_steer
        alpha = math.atan2(-x_right, y_fwd)  # left positive, like the env's steering
        delta = pure_pursuit(alpha, dist, spec.wheelbase_m)
        if g.yaw_damping and speed > 1.0:
            implied = math.atan(yaw_rate * spec.wheelbase_m / speed)
            delta += g.yaw_damping * (delta - implied)
        self._last_steer = float(np.clip(delta / spec.max_steer_rad, -1.0, 1.0))
        return self._last_steer

    def target_speed(self, trajectory: np.ndarray, speed: float = np.inf) -> float:
        """The plan's speed ``speed_preview_s`` ahead (``pull_away_preview_s`` below
        ``pull_away_speed_m_s``), within [0, max_speed_m_s] [m/s]."""
        g = self.gains
        t = point_times(len(trajectory))
        preview = g.pull_away_preview_s if speed < g.pull_away_speed_m_s else g.speed_preview_s
        v = float(np.interp(preview, t, np.asarray(trajectory, dtype=float)[:, 2]))
        return min(max(v, 0.0), g.max_speed_m_s)

    def curve_speed(self, trajectory: np.ndarray) -> float:
        """The highest speed [m/s] from which every bend of the plan's path (its heading change over
        ``curve_window_m``) can be reached at ``sqrt(max_lateral_accel / curvature)``, not below
        ``min_curve_speed_m_s``, braking at ``curve_decel_m_s2`` (inf: off, or no bend that limits)."""
        g = self.gains
        if not math.isfinite(g.max_lateral_accel_m_s2):
            return math.inf
        pts = np.vstack([[0.0, 0.0], np.asarray(trajectory, dtype=float)[:, :2]])
        seg = np.diff(pts, axis=0)
        length = np.linalg.norm(seg, axis=1)
        keep = length > 1e-3  # points where the plan stands still have no heading
        if keep.sum() < 2:
            return math.inf
        seg, length = seg[keep], length[keep]
        heading = np.unwrap(np.arctan2(-seg[:, 0], seg[:, 1]))  # left positive, 0 straight ahead
        mid = np.cumsum(length) - length / 2  # arc length at each segment's middle
        ahead = np.searchsorted(mid, mid + g.curve_window_m)
        has = ahead < len(mid)
        if not has.any():
            return math.inf
        i, j = np.flatnonzero(has), ahead[has]
        curvature = np.abs(heading[j] - heading[i]) / (mid[j] - mid[i])
        v_bend = np.maximum(np.sqrt(g.max_lateral_accel_m_s2 / np.maximum(curvature, 1e-6)), g.min_curve_speed_m_s)
        distance = np.maximum(mid[i] + g.plan_origin_m, 0.0)  # from this vehicle's origin to the bend's start
        return float(np.min(np.sqrt(v_bend ** 2 + 2.0 * g.curve_decel_m_s2 * distance)))

    def stop_distance(self, trajectory: np.ndarray) -> float:
        """Distance along the plan [m] to where it comes to a stop and stays: its first point slower than
        ``stop_speed_m_s`` from which it moves less than 0.5 m more (inf: no stop; a plan that starts
        slowly from rest and then drives on is no stop)."""
        traj = np.asarray(trajectory, dtype=float)
        s = distance_along(traj)
        stays = (traj[:, 2] < self.gains.stop_speed_m_s) & (s[-1] - s < 0.5)
        return float(s[np.argmax(stays)]) if stays.any() else math.inf

    def profile_decel(self, trajectory: np.ndarray, speed: float) -> float:
        """The deceleration [m/s^2] that brings ``speed`` down to every slower point's planned speed by
        the time the vehicle reaches it along the plan (the largest of them; 0 when none is slower)."""
        traj = np.asarray(trajectory, dtype=float)
        s = distance_along(traj) + self.gains.plan_origin_m  # from this vehicle's origin
        v = np.maximum(traj[:, 2], 0.0)
        slower = (v < speed) & (s > 0.0)
        if not slower.any():
            return 0.0
        return float(np.max((speed * speed - v[slower] ** 2) / (2.0 * np.maximum(s[slower], 0.05))))

    def slowdown_decel(self, trajectory: np.ndarray, speed: float) -> float:
        """The plan's largest mean deceleration [m/s^2] from ``speed`` to its points at least
        ``slowdown_from_s`` ahead, ``(speed - v_i) / t_i`` (0 when none is slower)."""
        traj = np.asarray(trajectory, dtype=float)
        t = point_times(len(traj))
        far = t >= self.gains.slowdown_from_s - 1e-9
        if not far.any():
            return 0.0
        return max(float(np.max((speed - np.maximum(traj[far, 2], 0.0)) / t[far])), 0.0)

    def act(self, trajectory: np.ndarray, speed: float, yaw_rate: float = 0.0,
            speed_plan: np.ndarray | None = None, turning: bool = False) -> np.ndarray:
        """Steer along ``trajectory``; control the speed along ``speed_plan`` (another plan of the same
        kind whose speeds and stop are followed: a second model's, ``TrajectoryAgent(speed_checkpoint=...)``),
        or along ``trajectory`` itself when None. ``turning``: the command is a turn (left or right),
        where the target is held to ``turn_max_speed_m_s``."""
        steer = self.steer(np.asarray(trajectory, dtype=float), speed, yaw_rate)
        trajectory = np.asarray(trajectory if speed_plan is None else speed_plan, dtype=float)
        if self.gains.speed_scale != 1.0:
            trajectory = trajectory * np.array([1.0, 1.0, self.gains.speed_scale])
        target = self.target_speed(trajectory, speed)
        if math.isfinite(self.gains.urgent_slowdown_m_s):
            slowest = max(float(trajectory[:, 2].min()), 0.0)
            if speed - slowest > self.gains.urgent_slowdown_m_s:
                target = min(target, slowest)
        target = min(target, self.curve_speed(trajectory))
        if turning:
            target = min(target, self.gains.turn_max_speed_m_s)
        committed = self.gains.commits_stop(trajectory, speed)
        if committed:  # the speed a steady commit_stop_decel_m_s2 reaches speed_preview_s ahead
            target = min(target, max(speed - self.gains.commit_stop_decel_m_s2 * self.gains.speed_preview_s, 0.0))
        if target < self.gains.stop_speed_m_s:
            target = 0.0
        stop = self.stop_distance(trajectory) + self.gains.plan_origin_m  # from this vehicle's origin
        min_decel = speed * speed / (2.0 * max(stop, 0.05)) if math.isfinite(stop) and speed > 0.0 else 0.0
        if committed:
            min_decel = max(min_decel, self.gains.commit_stop_decel_m_s2)
        if math.isfinite(self.gains.profile_decel_min_m_s2):
            profile = self.profile_decel(trajectory, speed)
            if profile > self.gains.profile_decel_min_m_s2:
                min_decel = max(min_decel, profile)
        if math.isfinite(self.gains.slowdown_decel_min_m_s2) and speed > self.gains.pull_away_speed_m_s:
            rate = self.slowdown_decel(trajectory, speed)
            if rate > self.gains.slowdown_decel_min_m_s2:
                min_decel = max(min_decel, rate)
        throttle, brake = self.speed.control(target, speed, self.dt_s, min_decel=min_decel)
        return np.array([steer, throttle, brake], dtype=np.float32)
