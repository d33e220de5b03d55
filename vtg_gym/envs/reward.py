"""The dense reward of the driving env, built on route progress.

Per control step::

    r = progress_per_m * (metres driven along the route this step)
        - lane_offset_per_m * |lane offset|
        - heading_per_rad * |heading error|
        - overspeed_per_m_s * max(0, speed - target speed)

and on the last step ``- collision`` (any collision), ``- off_route`` or ``+ goal``. Driving the route
at the target speed earns about ``progress_per_m * target_speed * dt`` per step (0.74 at 40 km/h, 15 Hz).
"""

from __future__ import annotations

from vtg_gym.envs.config import RewardConfig
from vtg_gym.outcome import Outcome


def step_reward(cfg: RewardConfig, progress_m: float, lane_offset_m: float, heading_error_rad: float,
                speed_m_s: float, target_speed_m_s: float, outcome: str | None) -> float:
    r = (cfg.progress_per_m * progress_m
         - cfg.lane_offset_per_m * abs(lane_offset_m)
         - cfg.heading_per_rad * abs(heading_error_rad)
         - cfg.overspeed_per_m_s * max(0.0, speed_m_s - target_speed_m_s))
    if outcome == Outcome.COLLISION:
        r -= cfg.collision
    elif outcome == Outcome.OFF_ROUTE:
        r -= cfg.off_route
    elif outcome == Outcome.SUCCESS:
        r += cfg.goal
    return float(r)
