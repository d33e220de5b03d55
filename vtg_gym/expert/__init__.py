"""The privileged expert autopilot: the data collector's driver and the benchmark's upper bound.

It reads ``env.unwrapped.privileged()`` (route, ego state, vehicle spec, other road users), follows the
route's lane centre with pure pursuit, tracks a target speed (40 km/h by default) with a PI controller
on acceleration, slows for curves, follows vehicles ahead at a time gap and stops for pedestrians and
vehicles in its path. It drives any vehicle: every gain is scaled by the vehicle's spec.
"""

from vtg_gym.expert.agent import ExpertAgent
from vtg_gym.expert.config import ExpertConfig

__all__ = ["ExpertAgent", "ExpertConfig"]
