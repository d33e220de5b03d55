"""The expert's intended trajectory from where the ego is: the label of trajectory models in any state.

A recorded future is a label only where the expert drove it without a perturbation. The *plan* is what
the expert intends at step t, whoever is driving: the path of a kinematic bicycle steered by the
expert's own pure pursuit back onto the route (``paths.pursue``), timed by a speed profile that its
speed controller would follow towards the targets it knows at t:

    v_target(k) = min(cruise, curve limit at the route point reached, obstacle envelope)

where the obstacle envelope is the speed from which the expert can still stop at the blocker it brakes
for now (``ExpertDecision.obstacle_distance_m``), at its comfortable deceleration or the harder one it
needs; a vehicle ahead that moves our way caps the speed at the current limit instead. The speed then
follows ``dv/dt = clip(kp (v_target - v), -(max_brake + coast), max_accel)``.

The plan is ``PlanConfig.points`` points ``PlanConfig.stride_steps`` control steps apart (22 at 2 steps,
3 s at 15 Hz: VTGNet's convention), as (x right [m], y forward [m], v [m/s]) in the body frame of the
vehicle origin (the centre of the wheelbase on the ground) at t.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vtg_gym.expert.lateral import lookahead_distance
from vtg_gym.expert.longitudinal import curve_speed_limit
from vtg_gym.expert.paths import pursue
from vtg_gym.geometry import to_body_frame
from vtg_gym.collision import CollisionClass


@dataclass(frozen=True)
class PlanConfig:
    """Shape of the expert's plan.

    points: future points (22 in VTGNet). stride_steps: control steps between points (2).
    """

    points: int = 22
    stride_steps: int = 2


def speed_profile(v0: float, targets_at, steps: int, dt: float, kp_per_s: float, max_accel: float,
                  max_decel: float) -> tuple[np.ndarray, np.ndarray]:
    """Speeds after each of ``steps`` control steps and the distance travelled during each step.
    ``targets_at(dist_m, speed)`` gives the target speed [m/s] once ``dist_m`` has been driven."""
    v, dist = max(float(v0), 0.0), 0.0
    speeds, travel = np.empty(steps), np.empty(steps)
    for k in range(steps):
        target = targets_at(dist, v)
        if target < 0.3 and v < 1.0:  # the speed controller stands still
            v_new = 0.0
        else:
            accel = min(max(kp_per_s * (target - v), -max_decel), max_accel)
            v_new = max(v + accel * dt, 0.0)
        travel[k] = 0.5 * (v + v_new) * dt
        dist += travel[k]
        v = v_new
        speeds[k] = v
    return speeds, travel


def expert_plan(expert, state, plan: PlanConfig = PlanConfig()) -> np.ndarray:
    """The plan [points, 3] of ``expert`` (an ``ExpertAgent`` that has just acted on ``state``, the env's
    ``PrivilegedState`` of this step)."""
    cfg, spec, ego, route = expert.config, state.vehicle, state.ego, state.route
    decision = expert.last
    if decision is None:
        raise RuntimeError("expert_plan needs the expert's decision: call expert.act() on this step first")
    dt = state.config.dt
    steps = plan.points * plan.stride_steps
    cruise = (cfg.target_speed_kmh if cfg.target_speed_kmh is not None else state.config.target_speed_kmh) / 3.6
    s0 = float(state.route_progress_m)
    v_ob = float(decision.obstacle_limit_m_s)
    blocker = decision.blocker
    lead = (blocker is not None and blocker.kind == CollisionClass.VEHICLE
            and math.hypot(*blocker.velocity) >= cfg.standing_speed_m_s
            and math.cos(blocker.yaw - ego.yaw) > math.cos(math.radians(cfg.crossing_angle_deg)))
    decel = max(cfg.comfort_decel_m_s2, float(decision.required_decel_m_s2))

    def targets_at(dist: float, v: float) -> float:
        limit = curve_speed_limit(route, expert._curvature, s0 + dist, spec.length_m / 2.0, cfg.preview_m,
                                  cfg.max_lateral_accel_m_s2, cfg.min_curve_speed_kmh / 3.6, cfg.comfort_decel_m_s2)
        target = min(cruise, limit)
        if math.isfinite(v_ob):
            envelope = v_ob if lead else math.sqrt(max(v_ob * v_ob - 2.0 * decel * dist, 0.0))
            target = min(target, envelope)
        return target

    speeds, travel = speed_profile(ego.speed, targets_at, steps, dt, cfg.speed_kp_per_s, spec.max_accel_m_s2,
                                   spec.max_brake_m_s2 + spec.coast_decel_m_s2)
    look = np.array([lookahead_distance(v, cfg.lookahead_min_m, cfg.lookahead_gain_s, cfg.lookahead_max_m)
                     for v in np.concatenate([[max(ego.speed, 0.0)], speeds[:-1]])])
    fwd = np.array([math.cos(ego.yaw), math.sin(ego.yaw)])
    rear = ego.position[:2] - fwd * (spec.wheelbase_m / 2.0)
    centres, _ = pursue(route, rear, ego.yaw, expert._s_rear, travel, look, spec.wheelbase_m, spec.max_steer_rad)
    idx = np.arange(plan.stride_steps, steps + 1, plan.stride_steps)
    out = np.empty((plan.points, 3), np.float32)
    out[:, :2] = to_body_frame(centres[idx], ego.position[:2], ego.yaw)  # x right, y forward
    out[:, 2] = speeds[idx - 1]
    return out
