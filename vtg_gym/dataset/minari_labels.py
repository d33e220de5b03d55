"""Imitation-learning transitions from an exported Minari dataset, with the label chosen explicitly.

Minari's ``actions`` are the *applied* actions, AddNoise perturbations included: training on them
teaches the noise. The imitation label is the expert's un-noised action, ``infos["expert_action"]``::

    import minari
    from vtg_gym.dataset.minari_labels import bc_trainer

    ds = minari.load_dataset("vtg/driving-v0")
    trainer = bc_trainer(ds, actions="expert", rng=np.random.default_rng(0))   # or actions="applied", knowingly
    trainer.train(n_batches=1000)
    env = ds.recover_environment(eval_env=True)
    action, _ = trainer.policy.predict(obs, deterministic=True)                # obs straight from env

Images are channels-first in the transitions (SB3's CNN convention; the env's are height x width x 3
like gymnasium's image envs); SB3's ``predict`` turns the env's images around by itself, as it does
for a PPO trained on the env. Needs the ``rl`` extra (imitation).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

ACTIONS = ("expert", "applied")


def policy_observation_space(space: Any) -> Any:
    """``space`` with its image Box channels-first (what SB3's CNN feature extractors take)."""
    import gymnasium as gym

    if isinstance(space, gym.spaces.Dict) and "image" in space.spaces:
        img = space["image"]
        h, w, c = img.shape
        return gym.spaces.Dict({**space.spaces, "image": gym.spaces.Box(0, 255, (c, h, w), img.dtype)})
    return space


def bc_trainer(dataset: Any, actions: Literal["expert", "applied"], rng: np.random.Generator, **bc_options: Any):
    """An imitation ``bc.BC`` on ``expert_transitions(dataset, actions)``, its policy's spaces those of
    the dataset (images channels-first); ``bc_options`` go to ``bc.BC`` (e.g. ``batch_size``)."""
    from imitation.algorithms import bc

    return bc.BC(observation_space=policy_observation_space(dataset.observation_space),
                 action_space=dataset.action_space, demonstrations=expert_transitions(dataset, actions), rng=rng,
                 **bc_options)


def expert_transitions(dataset: Any, actions: Literal["expert", "applied"], channels_first: bool = True):
    """imitation ``Transitions`` of every step of a Minari ``dataset`` exported by
    ``vtg_gym.dataset.minari_export``: observation t, its label (``"expert"``: the expert's
    un-noised action; ``"applied"``: what was applied, noise included), observation t + 1 and
    ``dones`` true on each episode's last step. ``infos`` carry ``noise`` (a perturbation active).
    ``channels_first`` stores the images as 3 x H x W (see the module docstring)."""
    from imitation.data import types

    if actions not in ACTIONS:
        raise ValueError(f"actions must be 'expert' (the un-noised label) or 'applied' (noise included), got {actions!r}")
    obs: dict[str, list[np.ndarray]] = {}
    nxt: dict[str, list[np.ndarray]] = {}
    acts, dones, noise = [], [], []
    for ep in dataset.iterate_episodes():
        n = len(ep.actions)
        if actions == "expert":
            if "expert_action" not in ep.infos:
                raise ValueError("this Minari dataset has no infos['expert_action'] (not a vtg_gym export)")
            acts.append(np.asarray(ep.infos["expert_action"][1:n + 1], np.float32))
        else:
            acts.append(np.asarray(ep.actions, np.float32))
        for key, value in ep.observations.items():
            value = np.asarray(value)
            if key == "image" and channels_first:
                value = value.transpose(0, 3, 1, 2)
            obs.setdefault(key, []).append(value[:n])
            nxt.setdefault(key, []).append(value[1:n + 1])
        d = np.zeros(n, bool)
        d[-1] = True
        dones.append(d)
        noise.append(np.asarray(ep.infos["noise"][1:n + 1], bool) if "noise" in ep.infos else np.zeros(n, bool))
    if not acts:
        raise ValueError("the Minari dataset has no episodes")
    noise_all = np.concatenate(noise)
    return types.Transitions(
        obs=types.DictObs({k: np.concatenate(v) for k, v in obs.items()}),
        acts=np.concatenate(acts),
        infos=np.array([{"noise": bool(x)} for x in noise_all]),
        next_obs=types.DictObs({k: np.concatenate(v) for k, v in nxt.items()}),
        dones=np.concatenate(dones),
    )
