"""Train an SB3 agent on a benchmark task: ``python -m agents.rl.train_sb3 --algo ppo --out runs/ppo_state``.

The env is the task's (town, vehicle, traffic, all five weathers) behind AddNoise with the benchmark's
5 s period, so the agent trains under the perturbations it is tested on. Every field below is a flag;
its docstring is its ``--help``. ``OUT`` gets

- ``model.zip``: the final model, saved with :func:`vtg_gym.sb3_agent.save_model` (the algorithm and
  env options travel with it), so ``python -m vtg_gym.benchmark --agent sb3 --agent-kwargs
  '{"path": "OUT/model.zip"}'`` drives it;
- ``last.zip``: written every ``--checkpoint-every`` env steps and on Ctrl-C; ``--resume`` continues
  from it (its step count, optimiser and, for off-policy algorithms, not the replay buffer);
- ``tb/``: TensorBoard logs (``tensorboard --logdir OUT/tb``); ``config.json``: the options.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from agents.dataclass_cli import as_dict, parse
from agents.rl.envs import TaskEnv
from vtg_gym.benchmark.tasks import TASKS
from vtg_gym.sb3_agent import ALGOS, algo_class, save_model
from vtg_gym.strict import json_object


@dataclass
class RLConfig:
    """Train an SB3 algorithm on one AddNoise benchmark task."""

    out: str
    """Run directory: model.zip, last.zip, tb/, config.json."""
    algo: str = field(default="ppo", metadata={"choices": lambda: list(ALGOS)})
    """SB3 algorithm."""
    task: str = field(default="TrainingConditions-Empty", metadata={"choices": lambda: list(TASKS)})
    """Benchmark task whose town, vehicle and traffic the agent trains in (all five weathers)."""
    observation: Literal["state", "camera", "camera+state"] = "state"
    """Observation type (the env card): state needs no rendering."""
    camera_height: int = 88
    """Camera height for camera observations [px]."""
    camera_width: int = 200
    """Camera width for camera observations [px]."""
    flat_camera: bool = False
    """With --observation camera: train on vtg_gym.wrappers.FlatCamera's vector (image, speed, command;
    not the global pose) through agents.rl.flat_camera.FlatCameraExtractor, the policy that
    train_imitation's camera BC and DAgger train, so --init-from can start from their policy.pt."""
    action: Literal["pedals", "accel"] = "pedals"
    """The policy's action: pedals, the env's [steer, throttle, brake]; accel, [steer, accel] with accel in
    [-1, 1] (> 0 throttle, < 0 brake; vtg_gym.wrappers.steer_accel): a regressed brake near 0 cannot
    hold the car still. --agent sb3 maps it back by itself."""
    timesteps: int = 1_000_000
    """Env steps in all (15 per simulated second)."""
    n_envs: int = 2
    """Parallel envs (SubprocVecEnv when > 1, one process each)."""
    noise: bool = True
    """AddNoise steering perturbations during training (the benchmark's 5 s period)."""
    seed: int = 0
    """Seed of the envs, the weights and the algorithm."""
    checkpoint_every: int = 50_000
    """Write last.zip every this many env steps."""
    resume: bool = False
    """Continue from OUT/last.zip."""
    init_from: str = ""
    """Start from the weights of this saved model (an SB3 zip, e.g. a run on an easier task) or
    SB3/imitation policy file (e.g. BC's policy.pt, for BC -> PPO); its network must match --algo-kwargs'."""
    critic_warmup: int = 0
    """For the first this many env steps only the value function trains: the actor's weights and
    log-std are held (PPO/A2C). With --init-from a BC or DAgger policy, the critic starts from nothing,
    and updates that follow its advantages would first undo the pretrained policy [env steps]."""
    device: str = "cpu"
    """torch device of the policy."""
    threads: int = 1
    """torch CPU threads of the learner (0: torch's default). 1 suits these small networks: more threads
    compete with the env workers for the cores."""
    algo_kwargs: str = "{}"
    """JSON of the algorithm's own keyword arguments, e.g. '{"n_steps": 512, "learning_rate": 1e-4}'."""
    reward: str = "{}"
    """JSON of reward weights that replace the env's defaults in training (fields of
    vtg_gym.envs.config.RewardConfig, e.g. '{"collision": 200}'); the benchmark does not use rewards."""

    def __post_init__(self) -> None:
        if self.algo not in ALGOS:
            raise ValueError(f"unknown --algo {self.algo!r}; valid: {', '.join(ALGOS)}")
        if self.task not in TASKS:
            raise ValueError(f"unknown --task {self.task!r}; valid: {', '.join(TASKS)}")
        json_object(self.algo_kwargs, "--algo-kwargs")
        if self.flat_camera and self.observation != "camera":
            raise ValueError(f"--flat-camera flattens the camera observation: it needs --observation camera, "
                             f"not {self.observation!r}")
        if self.flat_camera:
            from agents.rl.flat_camera import MIN_SIDE

            if min(self.camera_height, self.camera_width) < MIN_SIDE:
                raise ValueError(f"--flat-camera's NatureCNN needs a camera of at least {MIN_SIDE} px a side, "
                                 f"got {self.camera_height}x{self.camera_width}")
            self.policy()  # raises on policy_kwargs that clash with the flat camera's extractor
        self.reward_weights()  # raises on bad JSON or unknown fields
        if self.init_from and not Path(self.init_from).is_file():
            raise ValueError(f"--init-from: no file {self.init_from!r}")
        if self.init_from and self.resume:
            raise ValueError("--init-from starts a new run; --resume continues one: pass one of them")
        if self.threads < 0:
            raise ValueError(f"--threads must be >= 0, got {self.threads}")
        if self.critic_warmup < 0:
            raise ValueError(f"--critic-warmup must be >= 0, got {self.critic_warmup}")
        if self.critic_warmup and self.algo not in ("ppo", "a2c"):
            raise ValueError(f"--critic-warmup holds an actor-critic policy's actor (ppo, a2c), not {self.algo}'s")
        for name in ("timesteps", "n_envs", "checkpoint_every"):
            if getattr(self, name) < 1:
                raise ValueError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(self, name)}")

    def env_options(self) -> dict[str, Any]:
        """The env keywords that the saved model carries (not the task's own town, vehicle, traffic)."""
        opts: dict[str, Any] = {"observation": self.observation}
        if self.observation != "state":
            opts["camera"] = {"height": self.camera_height, "width": self.camera_width}
        return opts

    def reward_weights(self) -> dict[str, float]:
        """``--reward`` as a dict, checked against RewardConfig's fields."""
        from vtg_gym.envs.config import RewardConfig
        from vtg_gym.strict import check_keys

        weights = json_object(self.reward, "--reward")
        check_keys(RewardConfig, weights, "--reward")
        RewardConfig(**weights)
        return weights

    def policy(self) -> tuple[str, dict[str, Any]]:
        """The SB3 policy name and the algorithm's keyword arguments (--algo-kwargs, plus the flat
        camera's feature extractor in its policy_kwargs)."""
        kwargs = json.loads(self.algo_kwargs)
        if not self.flat_camera:
            return ("MlpPolicy" if self.observation == "state" else "MultiInputPolicy"), kwargs
        from agents.rl.flat_camera import FlatCameraExtractor

        extractor = dict(features_extractor_class=FlatCameraExtractor,
                         features_extractor_kwargs=dict(height=self.camera_height, width=self.camera_width))
        clash = sorted(set(extractor) & set(kwargs.get("policy_kwargs", {})))
        if clash:
            raise ValueError(f"--flat-camera sets policy_kwargs {clash} itself; leave them out of --algo-kwargs")
        kwargs["policy_kwargs"] = {**kwargs.get("policy_kwargs", {}), **extractor}
        return "MlpPolicy", kwargs


def make_env(cfg: RLConfig, rank: int) -> TaskEnv:
    """A factory of the ``rank``-th training env (picklable for SubprocVecEnv): the model's env options
    plus the training-only reward weights."""
    weights = cfg.reward_weights()
    options = {**cfg.env_options(), **({"reward": weights} if weights else {})}
    return TaskEnv(cfg.task, options, cfg.noise, cfg.seed + rank, cfg.action, flat_camera=cfg.flat_camera)


def init_weights(model: Any, path: Path) -> None:
    """Load ``path``'s policy weights into ``model`` (see ``--init-from``); ValueError if they do not fit.

    A source trained on a shorter ``state`` vector (an earlier layout: new features are only ever
    appended, ``vtg_gym.envs.state_obs``) is *widened*: every first-layer weight on the observation gets
    zero columns for the new features, so the model starts out acting exactly as the source and learns
    to use them (the function-preserving growth of Net2Net, Chen et al. 2016)."""
    import torch

    from vtg_gym.sb3_agent import SB3Agent

    source = SB3Agent(str(path)).policy
    state = source.state_dict()
    old_space, new_space = source.observation_space, model.policy.observation_space
    old_n, new_n = old_space.shape[0] if len(old_space.shape) == 1 else 0, new_space.shape[0] if len(
        new_space.shape) == 1 else 0
    target = model.policy.state_dict()
    if old_n and new_n > old_n:
        for key, w in state.items():
            want = target.get(key)
            if want is not None and w.ndim == 2 and w.shape[1] == old_n and want.shape == (w.shape[0], new_n):
                state[key] = torch.cat([w, torch.zeros(w.shape[0], new_n - old_n, dtype=w.dtype)], dim=1)
        print(f"--init-from {path}: widened its {old_n} observation inputs to {new_n} "
              f"(features {old_n}..{new_n - 1} start at zero weight)")
    try:
        model.policy.load_state_dict(state)
    except RuntimeError as e:
        raise ValueError(f"--init-from {path}: its network does not fit this model's ({e}); "
                         "pass the same net_arch in --algo-kwargs' policy_kwargs") from e


def actor_parameters(policy: Any) -> list[Any]:
    """The parameters of an SB3 ``ActorCriticPolicy`` that act (its actor network, action head and
    log-std), not the value function's; a shared feature extractor counts as the actor's."""
    critic = {id(p) for p in policy.value_net.parameters()}
    critic |= {id(p) for p in policy.mlp_extractor.value_net.parameters()}
    if getattr(policy, "vf_features_extractor", None) is not None and not policy.share_features_extractor:
        critic |= {id(p) for p in policy.vf_features_extractor.parameters()}
    return [p for p in policy.parameters() if id(p) not in critic]


def _atomic_save(model: Any, path: Path, cfg: RLConfig) -> None:
    tmp = path.with_name(f".{path.stem}.tmp.zip")
    written = save_model(model, tmp, cfg.env_options())
    os.replace(written, path)


def train(cfg: RLConfig, progress: bool = True) -> Path:
    """Train (or resume) and return the path of model.zip."""
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    if cfg.threads:
        import torch

        torch.set_num_threads(cfg.threads)
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.json").write_text(json.dumps(as_dict(cfg), indent=2))
    factories = [make_env(cfg, i) for i in range(cfg.n_envs)]
    venv = SubprocVecEnv(factories) if cfg.n_envs > 1 else DummyVecEnv(factories)
    algo = algo_class(cfg.algo)
    last = out / "last.zip"
    policy, algo_kwargs = cfg.policy()
    if cfg.resume:
        if not last.exists():
            raise FileNotFoundError(f"--resume: no {last} to continue from")
        model = algo.load(last, env=venv, device=cfg.device, tensorboard_log=str(out / "tb"))
    else:
        model = algo(policy, venv, seed=cfg.seed, device=cfg.device, tensorboard_log=str(out / "tb"), verbose=0,
                     **algo_kwargs)
        if cfg.init_from:
            init_weights(model, Path(cfg.init_from))

    class Checkpoint(BaseCallback):
        def __init__(self):
            super().__init__()
            self.next = (model.num_timesteps // cfg.checkpoint_every + 1) * cfg.checkpoint_every

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next:
                _atomic_save(self.model, last, cfg)
                self.next += cfg.checkpoint_every
            return True

    class CriticWarmup(BaseCallback):
        """Holds the actor (``--critic-warmup``) for the updates of the first ``critic_warmup`` steps."""

        def _on_step(self) -> bool:
            return True

        def _on_rollout_end(self) -> None:  # before the update of this rollout
            hold = self.model.num_timesteps <= cfg.critic_warmup
            for p in actor_parameters(self.model.policy):
                p.requires_grad_(not hold)
            if not hold and not getattr(self, "said", False):
                self.said = True
                if cfg.critic_warmup:
                    print(f"critic warm-up over at {self.model.num_timesteps} steps: the actor trains too")

    left = cfg.timesteps - model.num_timesteps
    try:
        if left > 0:
            callbacks = [Checkpoint()] + ([CriticWarmup()] if cfg.critic_warmup else [])
            model.learn(left, callback=callbacks, reset_num_timesteps=False, progress_bar=False,
                        tb_log_name=cfg.algo)
    except KeyboardInterrupt:
        _atomic_save(model, last, cfg)
        print(f"interrupted at {model.num_timesteps} steps: {last} written; continue with --resume")
        raise
    finally:
        venv.close()
    _atomic_save(model, last, cfg)
    final = out / "model.zip"
    _atomic_save(model, final, cfg)
    print(f"{cfg.algo} on {cfg.task} ({cfg.observation}{', flat' if cfg.flat_camera else ''}): {model.num_timesteps} steps; {final}")
    return final


def main(argv: list[str] | None = None) -> None:
    from vtg_gym.jobs.pool import interrupt_on_signals

    interrupt_on_signals()  # SIGTERM, and SIGINT in the background, stop it the way Ctrl-C does
    train(parse(RLConfig, argv, prog="python -m agents.rl.train_sb3"))


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
