"""``FlatCamera``: the camera observation as one float32 vector, for learners that take arrays only.

imitation 1.0.1's DAgger collector asserts array observations, and the ``camera`` observation is a
Dict. This wrapper lays the parts a driving policy needs into one ``Box`` with a fixed layout:

======================  ==========================  ==============================================
slice                   part                        values
======================  ==========================  ==============================================
``[0, H*W*3)``          ``image`` (H, W, 3), raveled row-major (HWC), raw pixel values 0..255
``[H*W*3]``             ``speed``                   forward speed [m/s], -20..80 (as the Dict)
``[H*W*3+1, H*W*3+4)``  ``command``, one-hot        left, right, straight
======================  ==========================  ==============================================

The Dict's ``odometry`` (x, y, yaw from the episode's start pose) is left out: a policy that knows where it is in one town
learns a map of it, not how to drive. :class:`FlatCameraLayout` holds the sizes and slices;
:func:`flatten` turns one Dict observation (or a batch of them) into the vector, which is what
``--agent sb3`` does for a policy whose features extractor declares ``flat_camera = (H, W)``
(``agents.rl.flat_camera.FlatCameraExtractor``, used by ``python -m agents.rl.train_imitation
--observation camera``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from vtg_gym.envs.drive_env import SPEED_HIGH_M_S, SPEED_LOW_M_S
from vtg_gym.routing.command import COMMAND_NAMES

#: Commands one-hot encoded (``vtg_gym.routing.command.Command``: left, right, straight).
N_COMMANDS = len(COMMAND_NAMES)


@dataclass(frozen=True)
class FlatCameraLayout:
    """Where each part of the camera observation lies in the flat vector of an ``height`` x ``width``
    image [px]."""

    height: int
    width: int

    def __post_init__(self) -> None:
        if self.height < 1 or self.width < 1:
            raise ValueError(f"a flat camera layout needs a positive image size, got {self.height}x{self.width}")

    @property
    def image_size(self) -> int:
        """Values of the image: ``height * width * 3``."""
        return self.height * self.width * 3

    @property
    def size(self) -> int:
        """Length of the vector: the image, the speed and the command one-hot."""
        return self.image_size + 1 + N_COMMANDS

    @property
    def image(self) -> slice:
        return slice(0, self.image_size)

    @property
    def speed(self) -> int:
        return self.image_size

    @property
    def command(self) -> slice:
        return slice(self.image_size + 1, self.size)

    def space(self) -> spaces.Box:
        """The vector's observation space."""
        low = np.zeros(self.size, np.float32)
        high = np.ones(self.size, np.float32)
        high[self.image] = 255.0
        low[self.speed], high[self.speed] = SPEED_LOW_M_S, SPEED_HIGH_M_S
        return spaces.Box(low, high, dtype=np.float32)

    @classmethod
    def of(cls, space: gym.Space) -> "FlatCameraLayout":
        """The layout of a camera Dict observation space (its ``image`` gives the size)."""
        if not (isinstance(space, spaces.Dict) and {"image", "speed", "command"} <= set(space.spaces)):
            raise ValueError(f"FlatCamera flattens a camera observation (a Dict with image, speed and command), "
                             f"got {space}")
        h, w, c = space["image"].shape
        if c != 3:
            raise ValueError(f"FlatCamera takes an (H, W, 3) image, got shape {space['image'].shape}")
        return cls(int(h), int(w))


def flatten(obs: Mapping[str, Any], layout: FlatCameraLayout) -> np.ndarray:
    """One camera Dict observation as a ``(layout.size,)`` float32 vector, or a batch (leading axis on
    every part, as a VecEnv gives) as ``(n, layout.size)``."""
    image = np.asarray(obs["image"])
    batch = image.ndim == 4
    if image.shape[-3:] != (layout.height, layout.width, 3):
        raise ValueError(f"the image is {image.shape[-3:]}, the layout's {(layout.height, layout.width, 3)}")
    n = image.shape[0] if batch else 1
    out = np.empty((n, layout.size), np.float32)
    out[:, layout.image] = image.reshape(n, -1)
    out[:, layout.speed] = np.asarray(obs["speed"], np.float32).reshape(n)
    command = np.asarray(obs["command"]).reshape(n).astype(int)
    if ((command < 0) | (command >= N_COMMANDS)).any():
        raise ValueError(f"command must be in 0..{N_COMMANDS - 1}, got {command.tolist()}")
    out[:, layout.command] = np.eye(N_COMMANDS, dtype=np.float32)[command]
    return out if batch else out[0]


class FlatCamera(gym.ObservationWrapper, gym.utils.RecordConstructorArgs):
    """The camera env (``observation="camera"``) with the flat vector of :func:`flatten` as observation."""

    def __init__(self, env: gym.Env):
        gym.utils.RecordConstructorArgs.__init__(self)  # so gymnasium can recreate the wrapped env from its spec
        super().__init__(env)
        self.layout = FlatCameraLayout.of(env.observation_space)
        self.observation_space = self.layout.space()

    def observation(self, observation: Mapping[str, Any]) -> np.ndarray:  # noqa: D102
        return flatten(observation, self.layout)
