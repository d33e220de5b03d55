"""The expert as a Stable-Baselines3 policy, for imitation's DAgger and BC rollouts.

imitation's ``SimpleDAggerTrainer(venv=..., expert_policy=...)`` wants a ``BasePolicy`` whose spaces
match the VecEnv. ``ExpertPolicy(venv)`` drives each sub-env of an in-process VecEnv (``DummyVecEnv``:
the expert reads ``venv.envs[i].unwrapped.privileged()``, so sub-envs must live in this process) with
its own :class:`ExpertAgent`. It ignores the observation it is given and notices new episodes by
itself (a new route), so ``episode_start`` is not needed. Needs the ``rl`` extra (SB3).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecEnvWrapper

from vtg_gym.expert.agent import ExpertAgent


def _dummy(venv: VecEnv) -> DummyVecEnv:
    while isinstance(venv, VecEnvWrapper):
        venv = venv.venv
    if not isinstance(venv, DummyVecEnv):
        raise TypeError(f"ExpertPolicy needs an in-process DummyVecEnv (it reads each env's privileged state), "
                        f"got {type(venv).__name__}")
    return venv


class ExpertPolicy(BasePolicy):
    """SB3 policy wrapping one :class:`ExpertAgent` per sub-env of ``venv``."""

    def __init__(self, venv: VecEnv, **expert_options: Any):
        super().__init__(venv.observation_space, venv.action_space)
        self._venv = _dummy(venv)
        self.agents = [ExpertAgent(**expert_options) for _ in self._venv.envs]
        self._ready = [False] * len(self.agents)

    def _predict(self, observation, deterministic: bool = False) -> th.Tensor:  # pragma: no cover - predict is overridden
        raise NotImplementedError("ExpertPolicy overrides predict()")

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = False):
        actions = []
        for i, (agent, env) in enumerate(zip(self.agents, self._venv.envs)):
            if not self._ready[i] or (episode_start is not None and bool(episode_start[i])):
                agent.reset(env)
                self._ready[i] = True
            actions.append(agent.act(None, None))
        return np.stack(actions).astype(np.float32), state
