"""A check shared by the camera policy tests: a saved policy drives a camera env through --agent sb3."""

import numpy as np
import pytest

from vtg_gym.sb3_agent import SB3Agent


def drives_a_camera_env(policy_path, height, width):
    """The policy drives a camera env of its size through --agent sb3, and refuses another size."""
    import gymnasium as gym

    import vtg_gym  # noqa: F401  (registers the envs)
    from vtg_gym.agent import EpisodeDescription

    agent = SB3Agent(str(policy_path))
    assert agent.needs_camera and agent.env_options == {"observation": "camera",
                                                        "camera": {"height": height, "width": width}}
    env = gym.make("vtg_gym/Drive-v0", **agent.env_options, route_length_m=(60.0, 100.0))
    try:
        obs, info = env.reset(seed=0)
        agent.reset(EpisodeDescription.of(env))
        action = agent.act(obs, info)
        assert action.shape == (3,) and env.action_space.contains(action.astype(np.float32))
    finally:
        env.close()
    other = gym.make("vtg_gym/Drive-v0", observation="camera", camera={"height": height + 4, "width": width})
    try:
        with pytest.raises(ValueError, match=f"trained on {height}x{width} camera images"):
            agent.reset(EpisodeDescription.of(other))
    finally:
        other.close()
