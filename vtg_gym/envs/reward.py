"""The dense reward of the driving env, built on route progress.

Per control step::

    r = progress_per_m * (metres driven along the route this step)
        - lane_offset_per_m * |lane offset|
        - heading_per_rad * |heading error|
        - overspeed_per_m_s * max(0, speed - target speed)

and on the last step ``- collision`` (any collision), ``- off_route`` or ``+ goal``. Driving the route
at the target speed earns about ``progress_per_m * target_speed * dt`` per step (0.74 at 40 km/h, 15 Hz).
``reward_terms`` gives each term apart (the env's ``info["reward_terms"]``, for RL users to inspect);
``total_reward`` is their sum.
"""

from __future__ import annotations

from vtg_gym.envs.config import RewardConfig
from vtg_gym.outcome import Outcome


#: The names of the reward's terms, in the order they are summed.
TERMS = ("progress", "lane_offset", "heading", "overspeed", "terminal")


def reward_terms(cfg: RewardConfig, progress_m: float, lane_offset_m: float, heading_error_rad: float,
                 speed_m_s: float, target_speed_m_s: float, outcome: str | None) -> dict[str, float]:
    """Each term of one step's reward, by the names of ``TERMS`` (penalties negative; ``terminal`` is
    ``-collision``, ``-off_route``, ``+goal`` or 0)."""
    terminal = 0.0
    if outcome == Outcome.COLLISION:
        terminal = -cfg.collision
    elif outcome == Outcome.OFF_ROUTE:
        terminal = -cfg.off_route
    elif outcome == Outcome.SUCCESS:
        terminal = cfg.goal
    return {"progress": float(cfg.progress_per_m * progress_m),
            "lane_offset": -float(cfg.lane_offset_per_m * abs(lane_offset_m)),
            "heading": -float(cfg.heading_per_rad * abs(heading_error_rad)),
            "overspeed": -float(cfg.overspeed_per_m_s * max(0.0, speed_m_s - target_speed_m_s)),
            "terminal": float(terminal)}


def total_reward(terms: dict[str, float]) -> float:
    """The step's reward: the sum of ``reward_terms`` in the order of ``TERMS``."""
    r = terms["progress"] + terms["lane_offset"] + terms["heading"] + terms["overspeed"]
    if terms["terminal"]:
        r += terms["terminal"]
    return float(r)

