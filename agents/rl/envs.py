"""The training env of a benchmark task, as a picklable factory (one per ``SubprocVecEnv`` worker)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass
class TaskEnv:
    """``TaskEnv("TrainingConditions-Empty", {"observation": "state"}, noise=True, seed=0)()`` builds the
    task's env (its town, vehicle and traffic, all five weathers) with the extra env ``options``, behind
    AddNoise with the benchmark's 5 s period (``noise=False``: no perturbation) and a Monitor that logs
    each episode's ``outcome``, and resets it with ``seed``. ``action="accel"`` puts
    :class:`~vtg_gym.wrappers.steer_accel.SteerAccel` between them: the agent acts in [steer, accel].
    ``flat_camera=True`` (a camera observation) puts :class:`~vtg_gym.wrappers.flat_camera.FlatCamera`
    there too: the observation is the camera's flat float32 vector."""

    task: str
    options: dict[str, Any] = field(default_factory=dict)
    noise: bool = True
    seed: int = 0
    action: str = "pedals"
    flat_camera: bool = False

    def __post_init__(self) -> None:
        from vtg_gym.strict import choice
        from vtg_gym.wrappers.steer_accel import ACTIONS

        choice(self.action, ACTIONS, "action")

    def __call__(self):
        import gymnasium as gym
        from stable_baselines3.common.monitor import Monitor

        import vtg_gym  # noqa: F401
        from vtg_gym.benchmark.tasks import TASKS
        from vtg_gym.wrappers.add_noise import AddNoise, NoiseConfig

        t = TASKS[self.task]
        env = gym.make("vtg_gym/Drive-v0", town=t.town, vehicle=t.vehicle, traffic=t.traffic, weather="all",
                       **self.options)
        env = AddNoise(env, NoiseConfig.benchmark(enabled=self.noise), seed=self.seed)
        if self.action == "accel":
            from vtg_gym.wrappers.steer_accel import SteerAccel

            env = SteerAccel(env)
        if self.flat_camera:
            from vtg_gym.wrappers.flat_camera import FlatCamera

            env = FlatCamera(env)
        env = Monitor(env, info_keywords=("outcome",))
        env.reset(seed=self.seed)
        return env
