"""``FlatCameraExtractor``: SB3 features of the flat camera vector (:mod:`vtg_gym.wrappers.flat_camera`).

It undoes the flattening inside the network: the image part goes back to ``(3, H, W)``, divided by
255, through SB3's ``NatureCNN`` (what ``MultiInputPolicy`` puts on a camera image), and its features
are concatenated with the speed and the command one-hot, as SB3's ``CombinedExtractor`` concatenates
a Dict's parts. So a policy of the flat vector is the Dict camera policy without the odometry, and
imitation's DAgger, which takes array observations only, can train it.

``flat_camera`` (``(H, W)``) tells ``--agent sb3`` to build the camera env of that size and flatten
its observations for the policy.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, NatureCNN

from vtg_gym.wrappers.flat_camera import FlatCameraLayout

#: The smallest image side NatureCNN takes (kernels 8/4, 4/2, 3/1) [px].
MIN_SIDE = 36


class FlatCameraExtractor(BaseFeaturesExtractor):
    """NatureCNN over the image of the flat camera vector of an ``height`` x ``width`` image, beside
    its speed and command (``cnn_dim`` image features)."""

    def __init__(self, observation_space: gym.spaces.Box, height: int, width: int, cnn_dim: int = 256):
        layout = FlatCameraLayout(height, width)
        if observation_space.shape != (layout.size,):
            raise ValueError(f"a flat camera vector of a {height}x{width} image has {layout.size} values, "
                             f"the observation space {observation_space.shape}")
        if min(height, width) < MIN_SIDE:
            raise ValueError(f"FlatCameraExtractor's NatureCNN needs images of at least {MIN_SIDE} px a side, "
                             f"got {height}x{width}")
        super().__init__(observation_space, features_dim=cnn_dim + layout.size - layout.image_size)
        self.layout = layout
        self.flat_camera = (height, width)
        image_space = gym.spaces.Box(0, 255, (3, height, width), np.uint8)
        self.cnn = NatureCNN(image_space, features_dim=cnn_dim, normalized_image=False)

    def forward(self, observations: th.Tensor) -> th.Tensor:  # noqa: D102
        n, (h, w) = observations.shape[0], self.flat_camera
        image = observations[:, self.layout.image].reshape(n, h, w, 3).permute(0, 3, 1, 2) / 255.0
        rest = observations[:, self.layout.image_size:]
        return th.cat([self.cnn(image), rest], dim=1)
