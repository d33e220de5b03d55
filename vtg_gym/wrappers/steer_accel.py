"""``SteerAccel``: a two-number action, steering and one longitudinal command, for learned policies.

The env's action is ``[steer, throttle, brake]``, and any brake above 0 wins over the throttle
(``vtg_gym/vehicles/vehicle.py``). A regression policy that imitates an expert who never brakes
while it drives learns a brake near, not at, 0: 0.0001 is enough to hold the car still at full
throttle (what stalled imitation's DAgger policy on empty roads). With one longitudinal number
``accel`` in [-1, 1] there is no such trap: ``accel > 0`` is throttle, ``accel < 0`` is brake, and a
small error is a small throttle or brake (the combined throttle/brake action of Roach, Zhang et al.
2021, for the same reason).

- :data:`ACCEL_SPACE`: ``Box(-1, 1, (2,), float32)``, ``[steer, accel]``.
- :func:`to_pedals`: ``[steer, accel] -> [steer, max(accel, 0), max(-accel, 0)]``.
- :func:`from_pedals`: the inverse on what the vehicle does: ``accel = -brake`` when braking, else
  ``throttle`` (the label of an expert's action).
- ``SteerAccel(env)``: the env (or an AddNoise stack: it perturbs only the steering) with this action.

``--action accel`` of ``agents.rl.train_sb3`` and ``agents.rl.train_imitation`` trains through it, and
``--agent sb3`` drives a model of this action space through :func:`to_pedals` by itself.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

#: The action types of the training CLIs: the env's own, and steer/accel through this wrapper.
ACTIONS = ("pedals", "accel")

#: The steer/accel action: [steer (-1 right lock .. 1 left lock), accel (-1 full brake .. 1 full throttle)].
ACCEL_SPACE = spaces.Box(-1.0, 1.0, (2,), np.float32)


def is_accel_space(space: gym.Space) -> bool:
    """``space`` is :data:`ACCEL_SPACE` (a model that acts in steer/accel)."""
    return (isinstance(space, spaces.Box) and space.shape == (2,)
            and np.array_equal(space.low, ACCEL_SPACE.low) and np.array_equal(space.high, ACCEL_SPACE.high))


def to_pedals(action) -> np.ndarray:
    """``[steer, accel]`` (or a batch ``(..., 2)``) as the env's ``[steer, throttle, brake]``."""
    a = np.asarray(action, dtype=np.float32)
    if a.shape[-1:] != (2,):
        raise ValueError(f"a steer/accel action has shape (2,) [steer, accel], got shape {a.shape}")
    accel = a[..., 1]
    return np.stack([a[..., 0], np.maximum(accel, 0.0), np.maximum(-accel, 0.0)], axis=-1).astype(np.float32)


def from_pedals(action) -> np.ndarray:
    """The env's ``[steer, throttle, brake]`` (or a batch ``(..., 3)``) as ``[steer, accel]``: a brake
    above 0 wins over the throttle, as in the vehicle."""
    a = np.asarray(action, dtype=np.float32)
    if a.shape[-1:] != (3,):
        raise ValueError(f"a pedal action has shape (3,) [steer, throttle, brake], got shape {a.shape}")
    accel = np.where(a[..., 2] > 0.0, -a[..., 2], a[..., 1])
    return np.stack([a[..., 0], accel], axis=-1).astype(np.float32)


class SteerAccel(gym.ActionWrapper, gym.utils.RecordConstructorArgs):
    """The wrapped env with :data:`ACCEL_SPACE` actions (see the module docstring)."""

    def __init__(self, env: gym.Env):
        gym.utils.RecordConstructorArgs.__init__(self)  # so gymnasium can recreate the wrapped env from its spec
        super().__init__(env)
        inner = env.action_space
        if not (isinstance(inner, spaces.Box) and inner.shape == (3,)):
            raise ValueError(f"SteerAccel wraps an env of [steer, throttle, brake] actions, got {inner}")
        self.action_space = ACCEL_SPACE

    def action(self, action) -> np.ndarray:  # noqa: D102
        return to_pedals(action)
