"""Gymnasium wrappers of the driving env: AddNoise steering perturbations."""

from vtg_gym.wrappers.add_noise import AddNoise, NoiseConfig, NoiseEvent

__all__ = ["AddNoise", "NoiseConfig", "NoiseEvent"]
