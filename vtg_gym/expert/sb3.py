"""The expert as a Stable-Baselines3 policy, for imitation's DAgger and BC rollouts.

imitation's trainers want a ``BasePolicy`` whose spaces match the VecEnv. ``ExpertPolicy(venv)`` drives
each sub-env with its own :class:`ExpertAgent`, in one of two ways:

- **any VecEnv** (``SubprocVecEnv`` too, under any VecEnv wrappers): make the envs with
  ``privileged_info=True`` and wrap the VecEnv in :class:`LatestInfos`; the expert then reads each
  sub-env's latest ``info["privileged"]``. This is the way for imitation's DAgger::

      venv = LatestInfos(SubprocVecEnv([make_env(i) for i in range(2)]))  # envs: privileged_info=True
      expert = ExpertPolicy(venv)

- **an in-process DummyVecEnv** without the option: the expert reads ``venv.envs[i].unwrapped.privileged()``.

It ignores the observation it is given and notices new episodes by itself, so ``episode_start`` is not
needed. Over a VecEnv of :class:`~vtg_gym.wrappers.steer_accel.SteerAccel` envs it answers in
``[steer, accel]`` (:func:`~vtg_gym.wrappers.steer_accel.from_pedals` of its own action). Needs the ``rl`` extra (SB3).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecEnvWrapper

from vtg_gym.envs.privileged_info import PRIVILEGED_KEY
from vtg_gym.expert.agent import ExpertAgent
from vtg_gym.wrappers.steer_accel import from_pedals, is_accel_space


class LatestInfos(VecEnvWrapper):
    """Keeps ``infos[i]``: the info that goes with sub-env ``i``'s current observation. After an
    auto-reset that is the new episode's reset info (SB3 keeps it in ``reset_infos``), not the
    terminal step's. The infos it passes on lack ``info["privileged"]`` (it stays here, for the
    expert), so that trajectories which imitation saves with their infos stay small."""

    def __init__(self, venv: VecEnv):
        super().__init__(venv)
        self.infos: list[dict[str, Any]] = [{} for _ in range(venv.num_envs)]

    def reset(self):
        obs = self.venv.reset()
        self.infos = [dict(i) for i in self.venv.unwrapped.reset_infos]
        return obs

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        resets = self.venv.unwrapped.reset_infos
        self.infos = [dict(resets[i]) if done else dict(info) for i, (done, info) in enumerate(zip(dones, infos))]
        return obs, rewards, dones, [{k: v for k, v in i.items() if k != PRIVILEGED_KEY} for i in infos]


def _find(venv: VecEnv, kind: type) -> VecEnv | None:
    while True:
        if isinstance(venv, kind):
            return venv
        if not isinstance(venv, VecEnvWrapper):
            return None
        venv = venv.venv


class ExpertPolicy(BasePolicy):
    """SB3 policy wrapping one :class:`ExpertAgent` per sub-env of ``venv``."""

    def __init__(self, venv: VecEnv, **expert_options: Any):
        super().__init__(venv.observation_space, venv.action_space)
        self._infos = _find(venv, LatestInfos)
        self._venv = None
        if self._infos is None:
            self._venv = _find(venv, DummyVecEnv)
            if self._venv is None:
                raise TypeError(f"ExpertPolicy needs the envs' privileged state: make them with privileged_info=True and "
                                f"wrap the VecEnv in vtg_gym.expert.sb3.LatestInfos, or use an in-process DummyVecEnv "
                                f"(got {type(venv).__name__})")
        self.agents = [ExpertAgent(**expert_options) for _ in range(venv.num_envs)]
        self._ready = [False] * len(self.agents)
        self._accel = is_accel_space(venv.action_space)

    def _answer(self, actions: list[np.ndarray]) -> np.ndarray:
        out = np.stack(actions).astype(np.float32)
        return from_pedals(out) if self._accel else out

    def _predict(self, observation, deterministic: bool = False) -> th.Tensor:  # pragma: no cover - predict is overridden
        raise NotImplementedError("ExpertPolicy overrides predict()")

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = False):
        if self._infos is not None:
            infos = self._infos.infos
            if not all(PRIVILEGED_KEY in i for i in infos):
                raise ValueError(f"ExpertPolicy: a sub-env's info has no {PRIVILEGED_KEY!r} (make the envs with "
                                 "privileged_info=True, and reset the VecEnv through LatestInfos first)")
            actions = [agent.act(None, info) for agent, info in zip(self.agents, infos)]
            return self._answer(actions), state
        actions = []
        for i, (agent, env) in enumerate(zip(self.agents, self._venv.envs)):
            if not self._ready[i] or (episode_start is not None and bool(episode_start[i])):
                agent.reset(env)
                self._ready[i] = True
            actions.append(agent.act(None, None))
        return self._answer(actions), state
