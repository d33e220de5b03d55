"""Any Stable-Baselines3 model or policy as a benchmark agent (``--agent sb3``).

    python -m vtg_gym.benchmark --agent sb3 --agent-kwargs '{"path": "runs/ppo/model.zip"}'

``path`` is one of

- an SB3 algorithm's saved model (``model.save("model.zip")``: PPO, A2C, SAC, TD3, DDPG). The
  algorithm class is read from the zip: the ``vtg_algo`` entry that ``save_model`` writes, else the
  policy's module (``stable_baselines3.sac.policies`` -> SAC) and, for the actor-critic policy PPO
  and A2C share, PPO's ``clip_range``. ``algo="ppo"`` names it instead;
- an SB3 or imitation policy file: ``policy.save(path)`` (SB3's ``BasePolicy.save``, as imitation's
  ``bc.policy.save``), or imitation's ``util.save_policy(policy, path)`` (the whole policy pickled).

The agent drives deterministically. The env options the model was trained with travel with it: a
model saved by :func:`save_model` carries its ``vtg_env_options``; otherwise the camera size is read
from its observation space. ``reset(episode)`` checks the model's observation and action spaces against
the env's and raises ValueError naming every key that differs. A model trained on an earlier, shorter
``state`` vector (features are only ever appended, ``vtg_gym.envs.state_obs``) is fed the first
features it knows, with a note. A model whose action space is the 2-d ``[steer, accel]`` box
(:mod:`vtg_gym.wrappers.steer_accel`, ``--action accel`` of the training CLIs) drives through
``to_pedals``. A policy whose features extractor declares ``flat_camera = (H, W)``
(``agents.rl.flat_camera.FlatCameraExtractor``: ``train_imitation --observation camera``) drives the
camera env of that size, its observations flattened by :func:`vtg_gym.wrappers.flat_camera.flatten`.

SB3 and imitation files are pickles (SB3's own ``load`` runs cloudpickle): load only files you trust.
Needs the ``rl`` extra (``pip install "vtg_gym[rl]"``).
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from vtg_gym.agent import EpisodeDescription
from vtg_gym.wrappers.flat_camera import FlatCameraLayout, flatten
from vtg_gym.wrappers.steer_accel import is_accel_space, to_pedals

#: SB3 algorithms by name (a literal table: a new one is one line).
ALGOS: dict[str, str] = {
    "ppo": "stable_baselines3:PPO",
    "a2c": "stable_baselines3:A2C",
    "sac": "stable_baselines3:SAC",
    "td3": "stable_baselines3:TD3",
    "ddpg": "stable_baselines3:DDPG",
}


def _sb3() -> Any:
    try:
        import stable_baselines3
    except ImportError as e:  # pragma: no cover - the rl extra is part of .[all]
        raise ImportError('--agent sb3 needs Stable-Baselines3: pip install "vtg_gym[rl]"') from e
    return stable_baselines3


def algo_class(name: str) -> type:
    if name not in ALGOS:
        raise ValueError(f"unknown SB3 algorithm {name!r}; valid: {', '.join(ALGOS)}")
    module, _, attr = ALGOS[name].partition(":")
    return getattr(__import__(module), attr)


def save_model(model: Any, path: str | Path, env_options: dict[str, Any] | None = None) -> Path:
    """``model.save(path)`` with the algorithm's name and the env options it trained with, so
    ``--agent sb3`` knows how to load it and which env to build."""
    algo = next((k for k in ALGOS if type(model).__name__ == algo_class(k).__name__), None)
    model.vtg_algo = algo
    model.vtg_env_options = dict(env_options or {})
    path = Path(path)
    path = path if path.suffix else path.with_suffix(".zip")  # SB3 adds .zip only to a bare name
    model.save(path)
    return path


def infer_algo(data: dict[str, Any]) -> str:
    """The algorithm of a saved SB3 model from its ``data`` (see the module docstring)."""
    if data.get("vtg_algo") in ALGOS:
        return str(data["vtg_algo"])
    module = getattr(data.get("policy_class"), "__module__", "") or ""
    for name in ("sac", "td3", "ddpg"):
        if f"stable_baselines3.{name}." in module:
            return name
    if "clip_range" in data:
        return "ppo"
    if "normalize_advantage" in data or "use_rms_prop" in data or "ent_coef" in data:
        return "a2c"
    raise ValueError(f"cannot tell the SB3 algorithm of this model (policy {module or '?'}); "
                     f"pass algo= one of {', '.join(ALGOS)}")


def _load_policy_file(path: Path, device: str, policy_class: str | None) -> Any:
    """A policy saved with ``BasePolicy.save`` (a dict of constructor ``data`` and ``state_dict``;
    SB3's own ``BasePolicy.load`` fails under torch's weights-only default) or pickled whole."""
    import torch
    from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy, MultiInputActorCriticPolicy

    try:
        obj = torch.load(path, map_location=device, weights_only=False)  # a pickle (see the module docstring)
    except Exception as e:
        raise ValueError(f"{path} is neither an SB3 model zip nor a saved SB3/imitation policy ({e})") from e
    if isinstance(obj, BasePolicy):
        return obj
    if not (isinstance(obj, dict) and {"data", "state_dict"} <= set(obj)):
        raise ValueError(f"{path} is neither an SB3 model zip nor a saved SB3/imitation policy")
    if policy_class:
        cls = _import(policy_class)
    else:  # imitation's BC/DAgger policies are SB3 actor-critic policies
        dict_obs = isinstance(obj["data"].get("observation_space"), gym.spaces.Dict)
        cls = MultiInputActorCriticPolicy if dict_obs else ActorCriticPolicy
    try:
        policy = cls(**obj["data"])
        policy.load_state_dict(obj["state_dict"])
    except (TypeError, RuntimeError) as e:
        raise ValueError(f"{path}: the saved policy is not a {cls.__name__}; pass policy_class='module:Class' "
                         f"of the class that saved it ({e})") from e
    return policy.to(device)


def _import(spec: str) -> Any:
    module, _, attr = spec.partition(":")
    obj = __import__(module, fromlist=[attr.split(".")[0]])
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


def _is_sb3_zip(path: Path) -> bool:
    """An SB3 model zip (a ``data`` JSON member); torch's own files are zips too, without one."""
    if not zipfile.is_zipfile(path):
        return False
    with zipfile.ZipFile(path) as z:
        return "data" in z.namelist()


def _image_key(space: gym.Space) -> str | None:
    if isinstance(space, gym.spaces.Dict):
        return "image" if "image" in space.spaces else None
    return None


def _same_box(a: gym.Space, b: gym.Space) -> bool:
    """Equal spaces, an image that differs only by SB3's channel-first transpose counting as equal."""
    if isinstance(a, gym.spaces.Box) and isinstance(b, gym.spaces.Box):
        if a.shape == b.shape:
            return a.dtype == b.dtype
        return len(a.shape) == 3 and a.shape == (b.shape[2], b.shape[0], b.shape[1]) and a.dtype == b.dtype
    return a == b


def _state_prefix(model_space: gym.Space, env_space: gym.Space) -> int | None:
    """How many leading ``state`` features a model trained on an earlier, shorter vector takes (None:
    the spaces are not two 1-D state boxes, the model's the shorter)."""
    if not (isinstance(model_space, gym.spaces.Box) and isinstance(env_space, gym.spaces.Box)):
        return None
    if len(model_space.shape) != 1 or len(env_space.shape) != 1 or model_space.dtype != env_space.dtype:
        return None
    n = model_space.shape[0]
    if n >= env_space.shape[0] or not np.array_equal(model_space.low, env_space.low[:n]):
        return None
    return n if np.array_equal(model_space.high, env_space.high[:n]) else None


def space_mismatches(model_space: gym.Space, env_space: gym.Space) -> list[str]:
    """What differs between a model's observation space and an env's (empty: they fit)."""
    if isinstance(model_space, gym.spaces.Dict) and isinstance(env_space, gym.spaces.Dict):
        out = [f"the env has no {k!r}" for k in model_space.spaces if k not in env_space.spaces]
        out += [f"the model was not trained on {k!r}" for k in env_space.spaces if k not in model_space.spaces]
        out += [f"{k!r}: model {model_space[k]}, env {env_space[k]}" for k in model_space.spaces
                if k in env_space.spaces and not _same_box(model_space[k], env_space[k])]
        return out
    return [] if _same_box(model_space, env_space) else [f"model {model_space}, env {env_space}"]


def flat_camera_layout(policy: Any) -> FlatCameraLayout | None:
    """The flat camera layout of a policy whose features extractor declares ``flat_camera = (H, W)``."""
    extractor = getattr(policy, "features_extractor", None) or getattr(policy, "pi_features_extractor", None)
    size = getattr(extractor, "flat_camera", None)
    return None if size is None else FlatCameraLayout(int(size[0]), int(size[1]))


class SB3Agent:
    """A saved SB3 model or policy driving the env (see the module docstring)."""

    def __init__(self, path: str, algo: str | None = None, policy_class: str | None = None,
                 deterministic: bool = True, device: str = "cpu"):
        _sb3()
        p = Path(path)
        if not p.is_file():
            raise ValueError(f"SB3 model file {path!r} does not exist")
        self.path = p
        self.deterministic = bool(deterministic)
        self.algo: str | None = None
        self.env_options: dict[str, Any] = {}
        if _is_sb3_zip(p):
            from stable_baselines3.common.save_util import load_from_zip_file

            data, _, _ = load_from_zip_file(p, device=device, load_data=True)
            self.algo = algo or infer_algo(data)
            self.model = algo_class(self.algo).load(p, device=device)
            self.policy = self.model.policy
            self.env_options = dict(data.get("vtg_env_options") or {})
        else:
            self.policy = _load_policy_file(p, device, policy_class)
        self.policy.set_training_mode(False)
        self.observation_space = self.policy.observation_space
        self.action_space = self.policy.action_space
        self.accel = is_accel_space(self.action_space)  # acts in [steer, accel]: mapped to the pedals
        key = _image_key(self.observation_space)
        self.flat = flat_camera_layout(self.policy)  # a camera policy of the flattened vector
        self.needs_camera = key is not None or self.flat is not None
        self._take: int | None = None  # leading state features to feed (an older, shorter vector)
        space = self.observation_space
        if self.flat is not None:
            self.env_options.setdefault("observation", "camera")
            self.env_options.setdefault("camera", {"height": self.flat.height, "width": self.flat.width})
        if "observation" not in self.env_options:
            if isinstance(space, gym.spaces.Box) and len(space.shape) == 1:
                self.env_options["observation"] = "state"
            elif isinstance(space, gym.spaces.Dict) and "state" in space.spaces:
                self.env_options["observation"] = "camera+state"
        if key is not None and "camera" not in self.env_options:
            shape = self.observation_space[key].shape
            h, w = (shape[1], shape[2]) if shape[0] == 3 else (shape[0], shape[1])
            self.env_options["camera"] = {"height": int(h), "width": int(w)}

    def reset(self, episode: EpisodeDescription | gym.Env) -> None:
        """Check that the model fits ``episode``'s spaces (a description's, or, the older call, an env's)."""
        env = episode  # both carry the observation and action spaces, all this agent needs
        if self.flat is not None:
            self._check_flat(env.observation_space)
        take = None if self.flat is not None else _state_prefix(self.observation_space, env.observation_space)
        if take is not None and take != self._take:
            print(f"SB3 model {self.path} was trained on the first {take} of the env's "
                  f"{env.observation_space.shape[0]} state features: it is fed those")
        self._take = take
        problems = [] if take is not None or self.flat is not None else \
            space_mismatches(self.observation_space, env.observation_space)
        if self.accel:
            if not (isinstance(env.action_space, gym.spaces.Box) and env.action_space.shape == (3,)):
                problems.append(f"action space: model [steer, accel] {self.action_space}, env {env.action_space} "
                                "(not [steer, throttle, brake])")
        elif self.action_space != env.action_space:
            problems.append(f"action space: model {self.action_space}, env {env.action_space}")
        if problems:
            raise ValueError(f"SB3 model {self.path} does not fit this env: " + "; ".join(problems)
                             + " (train it on the benchmark's observation, or pass the env options it used)")

    def _check_flat(self, env_space: gym.Space) -> None:
        try:
            layout = FlatCameraLayout.of(env_space)
        except ValueError as e:
            raise ValueError(f"SB3 model {self.path} is a policy of the flat camera vector: {e}") from e
        if layout != self.flat:
            raise ValueError(f"SB3 model {self.path} was trained on {self.flat.height}x{self.flat.width} camera "
                             f"images, the env renders {layout.height}x{layout.width} (pass its camera size)")

    def act(self, obs: Any, info: dict[str, Any]) -> np.ndarray:  # noqa: D102
        if self.flat is not None:
            obs = flatten(obs, self.flat)
        if self._take is not None:
            obs = np.asarray(obs)[..., :self._take]
        action, _ = self.policy.predict(obs, deterministic=self.deterministic)
        if self.accel:
            return to_pedals(np.asarray(action, np.float32).reshape(2))
        return np.asarray(action, np.float32).reshape(3)
