"""The expert's tunable numbers, with units."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ExpertConfig:
    """Options of the expert autopilot.

    target_speed_kmh: cruise speed [km/h]; None uses the env's ``DriveConfig.target_speed_kmh`` (40).
    lookahead_min_m, lookahead_gain_s, lookahead_max_m: pure-pursuit look-ahead distance from the rear
        axle, ``clip(min + gain * speed, min, max)`` [m, s, m].
    yaw_damping: steering correction per radian of difference between the pure-pursuit angle and the
        angle the measured yaw rate implies (``atan(yaw_rate * wheelbase / speed)``); it damps
        fishtailing after a perturbation, most of all on the short motorcycle, and counter-steers a
        perturbation as soon as it turns the vehicle: after the strongest one (half of full lock for
        1 s at 40 km/h, straight road) the motorcycle strays 1.5 m from its lane centre at 1.25 and
        2.1 m (over the kerb, into the lamps) at 0.7, the car 0.6 m and 0.8 m. Up to 1.25 the
        steering in normal driving is as smooth as at 0.7; from 1.5 on it starts ringing at the 15 Hz
        control rate [-].
    max_lateral_accel_m_s2: speed in curves is limited to ``sqrt(a_lat / curvature)`` [m/s^2].
    min_curve_speed_kmh: never plan slower than this for a curve alone [km/h].
    curvature_window_m: curvature is the heading change over this arc length, centred [m].
    preview_m: how far ahead curves and obstacles are considered [m].
    comfort_decel_m_s2: deceleration used to plan slowing for curves and obstacles [m/s^2].
    speed_kp_per_s, speed_ki_per_s2: PI gains of the speed controller, acceleration per m/s of error
        [1/s] and per m of integrated error [1/s^2].
    integral_limit_m: clamp of the integrated speed error [m s^-1 s].
    stop_gap_m: bumper-to-footprint distance at which the expert stands still behind an obstacle [m].
    crossing_gap_m: extra stop distance before a vehicle that crosses or turns across the path (heading
        more than ``crossing_angle_deg`` off the route's): it keeps the ego out of that vehicle's swept
        turn, where traffic that yields to the ego would wait for it, and both would stand still [m].
    crossing_angle_deg: see ``crossing_gap_m`` [deg].
    creep_clearance_m, creep_speed_kmh: a standing vehicle that pokes into the corridor but leaves at
        least this much room beside the ego's footprint is passed at this speed instead of waited for
        (traffic that yields to the ego may be waiting for it) [m, km/h].
    junction_gate: wait before a junction while another vehicle is inside it (see
        ``vtg_gym.expert.junctions``); stop_line_m: where to wait, before the route's connector [m];
        max_gate_decel_m_s2: the hardest braking used to stop there [m/s^2].
    heading_box_s, heading_box_margin_m, sweep_min_m, sweep_time_margin_s: the ego's own swept footprint,
        grown by ``heading_box_margin_m`` on every side, along the path it will drive (``paths.rollout``:
        pure pursuit from where it is, which after a perturbation or half-way round a turn is not its
        heading) for ``max(sweep_min_m, speed * heading_box_s)``, and straight along its heading for
        ``speed * heading_box_s``: anyone it would overlap there (where they will be when the ego gets
        there, or ``sweep_time_margin_s`` earlier) is stopped for ``stop_gap_m / 2`` short [s, m, m, s].
    standing_speed_m_s: a road user slower than this stands still [m/s].
    arrival_accel_m_s2: the ego's acceleration assumed when timing where it will be (from a stop it
        gets somewhere much sooner than distance / speed) [m/s^2].
    conflict_window_m, conflict_margin_m, conflict_zone_cap_m, conflict_time_margin_s, other_accel_m_s2,
        yield_gap_m: right of way against vehicles whose way ahead is known (``Obstacle.path``; see
        ``vtg_gym.expert.conflicts``): how far along the route conflicts are looked for; the margin
        added to the other's half width around its path; the longest stretch of a zone that counts (a
        merge); the time margin between the two passing a zone; the acceleration assumed for the other
        entering it; and how far short of a zone the ego stops when it yields [m, m, m, s, m/s^2, m].
    deadlock_wait_s, deadlock_creep_m: the deadlock breaker: after standing ``deadlock_wait_s`` for
        standing vehicles only that are not going its way (each waiting for the other; a queue ahead
        is not a deadlock), with its own swept path clear, the ego creeps on at ``creep_speed_kmh`` for
        ``deadlock_creep_m``, braking for those vehicles only where its swept footprint meets them
        (pedestrians and moving vehicles count as always) [s, m].
    time_gap_s: extra following distance per m/s of the lead vehicle's speed [s].
    corridor_margin_m: an obstacle is in the path when its footprint comes within half the ego width
        plus this margin of the route's centre line [m].
    pedestrian_margin_m: extra corridor margin for pedestrians [m].
    prediction_horizon_s, prediction_step_s: obstacles are predicted along their known path (else at
        constant velocity) over this horizon at this step, and the ego along the route at its speed, to see who will cut in [s].
    """

    target_speed_kmh: float | None = None
    lookahead_min_m: float = 3.0
    lookahead_gain_s: float = 0.45
    lookahead_max_m: float = 9.0
    yaw_damping: float = 1.25
    max_lateral_accel_m_s2: float = 2.0
    min_curve_speed_kmh: float = 12.0
    curvature_window_m: float = 3.0
    preview_m: float = 45.0
    comfort_decel_m_s2: float = 2.5
    speed_kp_per_s: float = 1.2
    speed_ki_per_s2: float = 0.15
    integral_limit_m: float = 4.0
    stop_gap_m: float = 4.0
    time_gap_s: float = 1.2
    crossing_gap_m: float = 6.0
    creep_clearance_m: float = 0.25
    creep_speed_kmh: float = 8.0
    junction_gate: bool = True
    stop_line_m: float = 1.0
    max_gate_decel_m_s2: float = 6.0
    heading_box_s: float = 1.5
    heading_box_margin_m: float = 0.3
    sweep_min_m: float = 6.0
    sweep_time_margin_s: float = 0.5
    standing_speed_m_s: float = 0.3
    arrival_accel_m_s2: float = 2.0
    conflict_window_m: float = 40.0
    conflict_margin_m: float = 0.6
    conflict_zone_cap_m: float = 6.0
    conflict_time_margin_s: float = 1.5
    other_accel_m_s2: float = 1.5
    yield_gap_m: float = 1.0
    deadlock_wait_s: float = 5.0
    deadlock_creep_m: float = 6.0
    crossing_angle_deg: float = 25.0
    corridor_margin_m: float = 0.6
    pedestrian_margin_m: float = 1.0
    prediction_horizon_s: float = 3.0
    prediction_step_s: float = 0.25

    def __post_init__(self) -> None:
        for name in ("lookahead_min_m", "lookahead_max_m", "max_lateral_accel_m_s2", "curvature_window_m",
                     "preview_m", "comfort_decel_m_s2", "prediction_step_s", "sweep_min_m", "arrival_accel_m_s2",
                     "conflict_window_m", "other_accel_m_s2", "deadlock_wait_s", "deadlock_creep_m"):
            if getattr(self, name) <= 0:
                raise ValueError(f"ExpertConfig.{name} must be positive, got {getattr(self, name)}")
        if self.lookahead_max_m < self.lookahead_min_m:
            raise ValueError("ExpertConfig.lookahead_max_m must be >= lookahead_min_m")
        if self.target_speed_kmh is not None and self.target_speed_kmh <= 0:
            raise ValueError(f"ExpertConfig.target_speed_kmh must be positive, got {self.target_speed_kmh}")
