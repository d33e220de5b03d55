"""Gymnasium wrappers of the driving env: AddNoise steering perturbations, the SteerAccel action."""

from vtg_gym.wrappers.add_noise import AddNoise, NoiseConfig, NoiseEvent
from vtg_gym.wrappers.steer_accel import ACCEL_SPACE, SteerAccel, from_pedals, to_pedals

__all__ = ["ACCEL_SPACE", "AddNoise", "NoiseConfig", "NoiseEvent", "SteerAccel", "from_pedals", "to_pedals"]
