"""Train imitation-library BC or DAgger on a benchmark task, labelled by the expert:
``python -m agents.rl.train_imitation --method dagger --out runs/dagger_state``.

Both learn a policy of the ``state`` observation by default. ``--observation camera`` learns from the
camera instead (``--camera-height``/``--camera-width`` set its size): the image, speed and command as
one float32 vector (:class:`vtg_gym.wrappers.flat_camera.FlatCamera`; imitation 1.0.1's DAgger collector
takes array observations only), which :class:`agents.rl.flat_camera.FlatCameraExtractor` unflattens into
SB3's NatureCNN over the image beside the speed and the command one-hot. ``--agent sb3`` flattens the
benchmark's camera observation for such a policy by itself. Camera BC from a collected dataset goes
through a Minari export instead, see ``vtg_gym.dataset.minari_labels``.
The envs are the task's behind AddNoise (the benchmark's 5 s period) with ``privileged_info=True``,
in a ``SubprocVecEnv``: the expert labels from each step's ``info["privileged"]``
(:class:`vtg_gym.expert.sb3.ExpertPolicy` over :class:`~vtg_gym.expert.sb3.LatestInfos`). Every label
is the expert's own un-noised action; AddNoise perturbs only what is applied.

- ``--method bc``: the expert drives ``--expert-steps`` steps; BC trains on them (``--epochs``).
- ``--method dagger``: imitation's ``DAggerTrainer`` over ``--rounds`` rounds of
  ``expert_steps / rounds`` labelled steps each. Round 0 is driven by the expert; then the learner
  drives a growing share of the steps (beta falls linearly to 0 in the last round), the expert labels
  every one, and BC retrains on everything after each round (``--epochs``).

The same ``--expert-steps`` gives both the same number of expert labels (whole episodes: a round or the
BC collection ends with the episode that crosses its share). ``OUT`` gets ``policy.pt`` (an SB3
``ActorCriticPolicy``: ``python -m vtg_gym.benchmark --agent sb3 --agent-kwargs '{"path": "OUT/policy.pt"}'``),
``result.json`` (labels, rounds, wall time), ``config.json`` and ``log/`` (imitation's CSV and
TensorBoard logs: ``tensorboard --logdir OUT/log``); BC's demonstrations in ``demos/``,
DAgger's rounds in ``dagger/`` (``progress.pt``: the policy after the last finished round). ``--resume``
continues an interrupted run: BC reuses its saved demonstrations, DAgger its finished rounds and the
current round's finished episodes (the BC optimiser starts afresh).
Needs the ``rl`` extra (imitation).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from agents.dataclass_cli import as_dict, parse
from agents.rl.envs import TaskEnv
from vtg_gym.benchmark.tasks import TASKS
from vtg_gym.outcome import Outcome

#: The smallest camera side of the policy's NatureCNN [px] (``agents.rl.flat_camera.MIN_SIDE``; kept here so
#: that the CLI's checks do not import torch).
MIN_SIDE = 36


@dataclass
class ILConfig:
    """Train imitation BC or DAgger (expert labels) on the state or camera observation of one benchmark task."""

    out: str
    """Run directory: policy.pt, result.json, config.json, demos/ or dagger/."""
    method: Literal["bc", "dagger"] = "dagger"
    """bc: expert demonstrations only; dagger: the learner drives more and more, the expert labels."""
    task: str = field(default="TrainingConditions-Empty", metadata={"choices": lambda: list(TASKS)})
    """Benchmark task whose town, vehicle and traffic the agent trains in (all five weathers)."""
    expert_steps: int = 20_000
    """Expert-labelled env steps in all (15 per simulated second), over every DAgger round."""
    rounds: int = 5
    """DAgger rounds (--method dagger): expert_steps / rounds labels each."""
    epochs: int = 10
    """BC epochs over all the labels so far: at the end (bc) or after each round (dagger)."""
    batch_size: int = 256
    """BC minibatch size [transitions]."""
    lr: float = 1e-3
    """Adam learning rate of BC."""
    net_arch: tuple[int, ...] = (256, 256)
    """Hidden layer widths of the policy MLP (after the image's CNN with --observation camera)."""
    observation: Literal["state", "camera"] = "state"
    """The policy's observation: state, the kinematic feature vector; camera, the image, speed and command
    as one flat vector (vtg_gym.wrappers.flat_camera: imitation 1.0.1's DAgger takes arrays only)."""
    camera_height: int = 88
    """Camera image height with --observation camera [px]."""
    camera_width: int = 200
    """Camera image width with --observation camera [px]."""
    n_envs: int = 2
    """Parallel envs (SubprocVecEnv, one process each)."""
    action: Literal["pedals", "accel"] = "pedals"
    """The policy's action: pedals, the env's [steer, throttle, brake]; accel, [steer, accel] with accel in
    [-1, 1] (> 0 throttle, < 0 brake; vtg_gym.wrappers.steer_accel): a regressed brake near 0 cannot
    hold the car still. --agent sb3 maps it back by itself."""
    learner_deterministic: bool = False
    """DAgger: the learner drives by its policy's mean, as the benchmark drives it, instead of sampling
    from it (imitation's default). A sampled learner pulls away from rest by its noise where its mean
    would not, so the states it reaches are not the ones it meets in the benchmark."""
    noise: bool = True
    """AddNoise steering perturbations while collecting (the benchmark's 5 s period)."""
    seed: int = 0
    """Seed of the envs, the DAgger coin flips, the weights and the batches."""
    resume: bool = False
    """Continue an interrupted run in OUT."""

    def __post_init__(self) -> None:
        if self.task not in TASKS:
            raise ValueError(f"unknown --task {self.task!r}; valid: {', '.join(TASKS)}")
        for name in ("expert_steps", "rounds", "epochs", "batch_size", "n_envs"):
            if getattr(self, name) < 1:
                raise ValueError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(self, name)}")
        if not self.net_arch or min(self.net_arch) < 1:
            raise ValueError(f"--net-arch needs positive layer widths, got {self.net_arch}")
        if self.observation == "camera" and min(self.camera_height, self.camera_width) < MIN_SIDE:
            raise ValueError(f"--camera-height and --camera-width must be >= {MIN_SIDE} (the NatureCNN's smallest "
                             f"input), got {self.camera_height}x{self.camera_width}")
        if self.method == "dagger" and self.expert_steps < self.rounds:
            raise ValueError(f"--expert-steps ({self.expert_steps}) must be at least --rounds ({self.rounds})")


#: Env options of every policy's env besides its observation (empty: the task's own; tests shorten routes).
BASE_ENV_OPTIONS: dict = {}


def policy_env_options(cfg: ILConfig) -> dict:
    """The env options of the learned policy: what the benchmark builds for it (no privileged info)."""
    options = {**BASE_ENV_OPTIONS, "observation": cfg.observation}
    if cfg.observation == "camera":
        options["camera"] = {"height": cfg.camera_height, "width": cfg.camera_width}
    return options


def make_venv(cfg: ILConfig):
    """The training VecEnv: the task's envs with ``privileged_info=True``, their infos kept for the expert;
    a camera observation flattened (:class:`~vtg_gym.wrappers.flat_camera.FlatCamera`)."""
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from vtg_gym.expert.sb3 import LatestInfos

    options = {**policy_env_options(cfg), "privileged_info": True}
    flat = cfg.observation == "camera"
    venv = SubprocVecEnv([TaskEnv(cfg.task, options, cfg.noise, cfg.seed + i, cfg.action, flat_camera=flat)
                          for i in range(cfg.n_envs)])
    return LatestInfos(venv)


def logger(out: Path):
    """imitation's logger, writing CSV and TensorBoard logs to ``OUT/log`` (nothing to stdout)."""
    from imitation.util import logger as imit_logger

    return imit_logger.configure(str(out / "log"), ["csv", "tensorboard"])


def bc_trainer(cfg: ILConfig, venv, out: Path, demonstrations=None):
    """imitation's ``BC`` with an ``ActorCriticPolicy`` whose MLP has ``cfg.net_arch`` (on the state; on
    the camera after :class:`~agents.rl.flat_camera.FlatCameraExtractor`, a NatureCNN over the image)."""
    from imitation.algorithms import bc
    from stable_baselines3.common.policies import ActorCriticPolicy
    import torch

    torch.manual_seed(cfg.seed)
    extractor = {}
    if cfg.observation == "camera":
        from agents.rl.flat_camera import FlatCameraExtractor

        extractor = dict(features_extractor_class=FlatCameraExtractor,
                         features_extractor_kwargs={"height": cfg.camera_height, "width": cfg.camera_width})
    policy = ActorCriticPolicy(venv.observation_space, venv.action_space, lambda _: cfg.lr,
                               net_arch=list(cfg.net_arch), **extractor)
    return bc.BC(observation_space=venv.observation_space, action_space=venv.action_space, policy=policy,
                 demonstrations=demonstrations, batch_size=cfg.batch_size, rng=np.random.default_rng(cfg.seed),
                 custom_logger=logger(out))


def drive_until(step, obs, labels_needed: int, n_envs: int) -> int:
    """From the VecEnv observation ``obs``, call ``obs, dones = step(obs)`` until the episodes that have
    ended hold ``labels_needed`` steps; returns how many they hold."""
    lengths, done_steps = np.zeros(n_envs, int), 0
    while done_steps < labels_needed:
        obs, dones = step(obs)
        lengths += 1
        done_steps += int(lengths[dones].sum())
        lengths[dones] = 0
    return done_steps


def train_bc(cfg: ILConfig, out: Path) -> dict:
    from imitation.data import rollout

    from agents.rl import demos
    from vtg_gym.expert.sb3 import ExpertPolicy

    venv = make_venv(cfg)
    try:
        demos_dir = out / "demos"
        if cfg.resume and demos_dir.exists():
            trajs = demos.load(demos_dir, venv.observation_space.dtype)
            print(f"bc: {sum(len(t) for t in trajs)} expert steps from {demos_dir}")
        else:
            venv.seed(cfg.seed)
            trajs = rollout.generate_trajectories(ExpertPolicy(venv), venv,
                                                  rollout.make_sample_until(min_timesteps=cfg.expert_steps),
                                                  rng=np.random.default_rng(cfg.seed))
            demos.save(demos_dir, trajs)
        labels = sum(len(t) for t in trajs)
        trainer = bc_trainer(cfg, venv, out, rollout.flatten_trajectories(trajs))
        trainer.train(n_epochs=cfg.epochs, progress_bar=False, log_interval=10**9)
        trainer.policy.save(str(out / "policy.pt"))
        return {"expert_labels": labels, "episodes": len(trajs),
                "successes": sum(t.infos is not None and t.infos[-1].get("outcome") == Outcome.SUCCESS for t in trajs)}
    finally:
        venv.close()


def train_dagger(cfg: ILConfig, out: Path) -> dict:
    import torch
    from imitation.algorithms import dagger

    from agents.rl.dagger_demos import SpaceDtypeDAggerTrainer
    from vtg_gym.expert.sb3 import ExpertPolicy

    venv = make_venv(cfg)
    scratch = out / "dagger"
    progress = scratch / "progress.pt"  # our own snapshot: imitation's pickles the trainer (weights_only fails)
    try:
        trainer = SpaceDtypeDAggerTrainer(venv=venv, scratch_dir=scratch, rng=np.random.default_rng(cfg.seed),
                                          beta_schedule=dagger.LinearBetaSchedule(max(cfg.rounds - 1, 1)),
                                          bc_trainer=bc_trainer(cfg, venv, out), custom_logger=logger(out))
        if cfg.resume and progress.exists():
            saved = torch.load(progress, weights_only=True)
            trainer.policy.load_state_dict(saved["policy"])
            trainer.round_num = int(saved["round"])  # the demos of rounds before it are on disk
            print(f"dagger: resumed at round {trainer.round_num} from {scratch}")
        per_round = cfg.expert_steps // cfg.rounds
        while trainer.round_num < cfg.rounds:
            r = trainer.round_num
            have = _round_labels(trainer, r)
            if have < per_round:
                venv.seed(cfg.seed + 1000 * r)  # each round its own routes (seeds of its first episodes)
                trainer.rng = np.random.default_rng([cfg.seed, r])  # the round's coin flips: the same on resume
                collector = trajectory_collector(trainer, cfg.learner_deterministic)
                expert = ExpertPolicy(collector)

                def step(obs):
                    actions, _ = expert.predict(obs)
                    obs, _, dones, _ = collector.step(actions)
                    return obs, dones

                drive_until(step, collector.reset(), per_round - have, cfg.n_envs)
            # log_rollouts_venv=None: imitation's DAgger otherwise drives 5 more episodes of the new policy
            # at every round's first batch, only to log their returns (most of a short run's time).
            trainer.extend_and_update(dict(n_epochs=cfg.epochs, progress_bar=False, log_interval=10**9,
                                           log_rollouts_venv=None))
            tmp = progress.with_suffix(".tmp")
            torch.save({"round": trainer.round_num, "policy": trainer.policy.state_dict()}, tmp)
            tmp.replace(progress)
            print(f"dagger: round {r} done (beta {trainer.beta_schedule(r):.2f}, "
                  f"{_round_labels(trainer, r)} labels)", flush=True)
        trainer.policy.save(str(out / "policy.pt"))
        rounds = [_round_labels(trainer, r) for r in range(cfg.rounds)]
        return {"expert_labels": int(sum(rounds)), "labels_per_round": rounds}
    finally:
        venv.close()


def trajectory_collector(trainer, deterministic: bool):
    """The trainer's collector for its current round; ``deterministic``: the learner acts by its mean."""
    collector = trainer.create_trajectory_collector()
    if deterministic:
        collector.get_robot_acts = lambda obs: trainer.policy.predict(obs, deterministic=True)[0]
    return collector


def _round_labels(trainer, round_num: int) -> int:
    """Steps in the episodes the trainer saved for ``round_num``."""
    from imitation.data import serialize

    paths = sorted(trainer._demo_dir_path_for_round(round_num).glob("*.npz"))
    return int(sum(len(t) for p in paths for t in serialize.load(p)))


def train(cfg: ILConfig) -> Path:
    """Train (or resume) and return the path of policy.pt."""
    out = Path(cfg.out)
    if out.exists() and any(out.iterdir()) and not cfg.resume:
        raise FileExistsError(f"{out} is not empty: pass --resume to continue that run, or another --out")
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.json").write_text(json.dumps(as_dict(cfg), indent=2))
    t0 = time.time()
    result = (train_bc if cfg.method == "bc" else train_dagger)(cfg, out)
    result.update(method=cfg.method, task=cfg.task, action=cfg.action, wall_s=round(time.time() - t0, 1),
                  env_options=policy_env_options(cfg))
    (out / "result.json").write_text(json.dumps(result, indent=2))
    print(f"{cfg.method} on {cfg.task}: {result['expert_labels']} expert labels in {result['wall_s']} s; "
          f"{out / 'policy.pt'}")
    return out / "policy.pt"


def main(argv: list[str] | None = None) -> None:
    from vtg_gym.jobs.pool import interrupt_on_signals

    interrupt_on_signals()  # SIGTERM, and SIGINT in the background, stop it the way Ctrl-C does
    train(parse(ILConfig, argv, prog="python -m agents.rl.train_imitation"))


if __name__ == "__main__":
    from vtg_gym.cli_main import run_main

    run_main(main)
