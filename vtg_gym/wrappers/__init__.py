"""Gymnasium wrappers of the driving env: AddNoise steering perturbations, the SteerAccel action, the
FlatCamera observation."""

from vtg_gym.wrappers.add_noise import AddNoise, NoiseConfig, NoiseEvent
from vtg_gym.wrappers.flat_camera import FlatCamera, FlatCameraLayout
from vtg_gym.wrappers.steer_accel import ACCEL_SPACE, SteerAccel, from_pedals, to_pedals

__all__ = ["ACCEL_SPACE", "AddNoise", "FlatCamera", "FlatCameraLayout", "NoiseConfig", "NoiseEvent", "SteerAccel", "from_pedals", "to_pedals"]
