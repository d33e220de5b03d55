"""vtg_gym: gymnasium driving environments on PyBullet for the VTGNet paper's AddNoise study.

``import vtg_gym`` registers the env ids (see ``vtg_gym.envs.registration.ENV_PRESETS``)::

    import gymnasium as gym, vtg_gym
    env = gym.make("vtg_gym/Drive-v0", town="Town01", vehicle="car", weather="clear_day")
"""

from vtg_gym.envs.registration import ENV_PRESETS, register_envs

__version__ = "0.1.0"

register_envs()

__all__ = ["ENV_PRESETS", "register_envs", "__version__"]
