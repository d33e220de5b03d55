"""``AddNoise``: periodic steering perturbations, as in the paper's data collection and benchmark.

Every ``period_s`` seconds (6 s when collecting, 5 s in the AddNoise benchmark; paper section V-A) a
perturbation starts, lasts a random 0.2..1.0 s and is added to whatever steering the agent commands;
throttle and brake pass through untouched. The result is clipped to the steering range [-1, 1].

**Shape** (as Codevilla et al.'s CIL data collection): a triangle. For a perturbation of ``n`` control
steps and signed peak ``m`` the noise at its step ``j`` is ``m * (1 - |2 (j + 0.5) / n - 1|)``: it
ramps up linearly to the peak at mid-duration and back down, is never zero inside the perturbation and
is exactly zero outside it. ``shape="box"`` holds ``m`` for the whole duration instead.

**Randomness**: the duration ``U(min_duration_s, max_duration_s)``, the sign (+/-1 with equal
probability) and the peak ``|m| ~ U(min_magnitude, max_magnitude)`` (fractions of full lock) are drawn
per perturbation from a generator seeded by ``reset(seed=s)`` (a stream independent of the env's own), so
the same seed gives the same perturbations for every agent. ``reset()`` without a seed continues the
generator.

**Info** (every step, and at reset): ``noise_active`` (bool: a perturbation acts on this step's
action), ``noise_steer`` (the noise added, within ±``max_magnitude``, before clipping; 0 outside
perturbations), ``steer_intended`` (the agent's steering), ``steer_applied`` (what was sent to the env),
``action_intended`` (the agent's whole action, float32[3]) and ``noise_events`` (perturbations begun so
far this episode). The env's own ``action_applied`` is the clipped action that reached the vehicle.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from vtg_gym.strict import choice, config_or_options, finite

NOISE_STREAM = 0x401_5E  # mixes the reset seed into a stream of its own
SHAPES = ("triangle", "box")


@dataclass(frozen=True)
class NoiseConfig:
    """Options of the AddNoise wrapper.

    period_s: time between the starts of two perturbations [s] (6 collecting, 5 benchmarking).
    first_onset_s: time of the first perturbation [s]; None means one period after the reset.
    min_duration_s, max_duration_s: each perturbation lasts U(min, max) seconds [s] (paper: 0.2..1.0).
    min_magnitude, max_magnitude: peak steering added, U(min, max), as a fraction of full lock [-].
    shape: ``"triangle"`` (ramp up and down) or ``"box"`` (constant).
    enabled: False passes actions through unchanged (the info keys are still written).
    """

    period_s: float = 6.0
    first_onset_s: float | None = None
    min_duration_s: float = 0.2
    max_duration_s: float = 1.0
    min_magnitude: float = 0.15
    max_magnitude: float = 0.5
    shape: str = "triangle"
    enabled: bool = True

    def __post_init__(self) -> None:
        choice(self.shape, SHAPES, "noise shape")
        for name in ("period_s", "min_duration_s", "max_duration_s", "min_magnitude", "max_magnitude"):
            finite(getattr(self, name), f"NoiseConfig.{name}", at_least=0.0)
        if self.first_onset_s is not None:
            finite(self.first_onset_s, "NoiseConfig.first_onset_s", at_least=0.0)
        if self.period_s <= 0:
            raise ValueError(f"NoiseConfig.period_s must be positive, got {self.period_s}")
        if not 0 < self.min_duration_s <= self.max_duration_s:
            raise ValueError(f"NoiseConfig durations must satisfy 0 < min <= max, got {self.min_duration_s}, {self.max_duration_s}")
        if self.max_duration_s >= self.period_s:
            raise ValueError(f"NoiseConfig.max_duration_s ({self.max_duration_s}) must be shorter than period_s ({self.period_s})")
        if not 0 <= self.min_magnitude <= self.max_magnitude <= 2:
            raise ValueError(f"NoiseConfig magnitudes must satisfy 0 <= min <= max <= 2, got {self.min_magnitude}, {self.max_magnitude}")

    @classmethod
    def collecting(cls, **changes: Any) -> "NoiseConfig":
        """The data-collection setting: every 6 s."""
        return cls(**dict(dict(period_s=6.0), **changes))

    @classmethod
    def benchmark(cls, **changes: Any) -> "NoiseConfig":
        """The AddNoise benchmark setting: every 5 s."""
        return cls(**dict(dict(period_s=5.0), **changes))


@dataclass(frozen=True)
class NoiseEvent:
    """One perturbation: starts at control step ``start``, lasts ``steps`` steps, signed peak ``peak``."""

    start: int
    steps: int
    peak: float

    def value(self, step: int, shape: str) -> float:
        j = step - self.start
        if not 0 <= j < self.steps:
            return 0.0
        if shape == "box":
            return self.peak
        return self.peak * (1.0 - abs(2.0 * (j + 0.5) / self.steps - 1.0))


class AddNoise(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Add periodic steering perturbations to a vtg_gym driving env (see the module docstring).

    ``AddNoise(env, NoiseConfig(period_s=5.0))`` or ``AddNoise(env, period_s=5.0)``.
    """

    def __init__(self, env: gym.Env, config: NoiseConfig | None = None, *, seed: int | None = None, **options: Any):
        super().__init__(env)
        self.config = config_or_options(NoiseConfig, config, options, "AddNoise")
        # The options as plain values, so gymnasium can recreate the wrapped env from its spec (and write it as JSON).
        gym.utils.RecordConstructorArgs.__init__(self, seed=seed, **dataclasses.asdict(self.config))
        self._rng = np.random.default_rng(np.random.SeedSequence([NOISE_STREAM] + ([seed] if seed is not None else [])))
        env_config = getattr(env.unwrapped, "config", None)
        if not hasattr(env_config, "dt"):
            raise TypeError(f"AddNoise times its perturbations by the env's control period, env.unwrapped.config.dt [s] "
                            f"(every vtg_gym driving env has one); {type(env.unwrapped).__name__} has none")
        self._dt = float(env_config.dt)
        self._step = 0
        self._event: NoiseEvent | None = None
        self._next_onset = 0
        self.events: list[NoiseEvent] = []

    def _onset_step(self, k: int) -> int:
        """Control step at which perturbation ``k`` (0, 1, ...) starts."""
        c = self.config
        first = c.period_s if c.first_onset_s is None else c.first_onset_s
        return int(round((first + k * c.period_s) / self._dt))

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self._rng = np.random.default_rng(np.random.SeedSequence([NOISE_STREAM, int(seed)]))
        obs, info = self.env.reset(seed=seed, options=options)
        self._step = 0
        self._event = None
        self.events = []
        self._next_onset = self._onset_step(0)
        zero = np.zeros(3, np.float32)
        info.update(noise_active=False, noise_steer=0.0, steer_intended=0.0, steer_applied=0.0,
                    action_intended=zero, noise_events=0)
        return obs, info

    def _noise(self) -> tuple[float, bool]:
        c = self.config
        if not c.enabled:
            return 0.0, False
        if self._step >= self._next_onset:
            duration = self._rng.uniform(c.min_duration_s, c.max_duration_s)
            sign = 1.0 if self._rng.random() < 0.5 else -1.0
            peak = sign * self._rng.uniform(c.min_magnitude, c.max_magnitude)
            self._event = NoiseEvent(self._step, max(1, int(round(duration / self._dt))), float(peak))
            self.events.append(self._event)
            self._next_onset = self._onset_step(len(self.events))
        ev = self._event
        if ev is None or not ev.start <= self._step < ev.start + ev.steps:
            return 0.0, False
        return ev.value(self._step, c.shape), True

    def step(self, action):
        intended = np.asarray(action, dtype=np.float32)
        if intended.shape != (3,):
            raise ValueError(f"action must have shape (3,) [steer, throttle, brake], got shape {intended.shape}")
        noise, active = self._noise()
        applied = intended.copy()
        if active:
            applied[0] = np.float32(np.clip(float(intended[0]) + noise, -1.0, 1.0))
        obs, reward, terminated, truncated, info = self.env.step(applied)
        self._step += 1
        info.update(noise_active=active, noise_steer=float(noise), steer_intended=float(intended[0]),
                    steer_applied=float(applied[0]), action_intended=intended.copy(), noise_events=len(self.events))
        return obs, reward, terminated, truncated, info
