"""What a collection run records: its options (``CollectConfig``) and the episode list they expand to.

Episode ids run over towns x vehicles x traffic x weathers x ``episodes_per_weather``, in that nesting
order. Each episode's reset seed comes from ``SeedSequence([seed, crc32(condition), k])``: it depends
on the run's seed, the episode's condition and its index within the condition, not on the workers or
on which other conditions the run has, so the same seed gives the same dataset.
"""

from __future__ import annotations

import dataclasses
import zlib
from dataclasses import dataclass, field

import numpy as np

from vtg_gym.strict import finite
from vtg_gym.weather.presets import PAPER_WEATHERS
from vtg_gym.wrappers.add_noise import NoiseConfig


@dataclass(frozen=True)
class EpisodeSpec:
    """One episode to record (or benchmark): its id, condition and reset seed."""

    episode_id: int
    town: str
    vehicle: str
    traffic: str
    weather: str
    seed: int
    index: int = 0  # index within its condition

    @property
    def condition(self) -> str:
        return f"{self.town}/{self.vehicle}/{self.traffic}/{self.weather}"


def condition_seed(seed: int, condition: str, index: int) -> int:
    """A 32-bit reset seed for episode ``index`` of ``condition`` in a run seeded ``seed``."""
    ss = np.random.SeedSequence([int(seed) & 0xFFFFFFFF, zlib.crc32(condition.encode()), int(index)])
    return int(ss.generate_state(1, np.uint32)[0])


@dataclass(frozen=True)
class CollectConfig:
    """Options of a collection run (the CLI's flags; see ``python -m vtg_gym.collect --help``).

    towns, vehicles, traffic, weathers: the conditions, each episode one combination.
    episodes_per_weather: episodes per (town, vehicle, traffic, weather).
    noise: AddNoise on (steering perturbations every ``noise_period_s``).
    noise_period_s: time between perturbations [s] (paper: 6).
    resolution: camera (height, width) [px].
    route_length_m: (min, max) random route length [m].
    seed: the run's seed.
    agent: the registered agent that drives (the expert); agent_kwargs: passed to its factory (e.g. a
        checkpoint for a learned agent).
    labeller: the agent whose un-noised action (``expert_action``) and plan (``expert_plan``) are the
        labels: the expert. When ``agent`` is another agent (DAgger: the learner drives, the expert
        labels the states it reaches), the labeller acts on every step too but only drives while it
        has taken over.
    takeover_offset_m: DAgger only: when the agent strays more than this from the lane centre [m], or
        the labeller brakes hard (brake >= 0.3) and the agent does not, the labeller drives until the
        ego is back within ``takeover_offset_m / 4`` and heading within 0.1 rad with the labeller not
        braking for ``takeover_s`` (0: never take over; the episode ends where the agent fails).
    takeover_s: how long the ego must be back on its lane before the agent drives again [s].
    semantic: also record each image's per-pixel semantic classes (``semantic``, uint8 HxW,
        ``vtg_gym.render.labels.SEMANTIC_CLASSES``): auxiliary targets for training.
    """

    towns: tuple[str, ...] = ("Town01",)
    vehicles: tuple[str, ...] = ("car",)
    traffic: tuple[str, ...] = ("dynamic",)
    weathers: tuple[str, ...] = PAPER_WEATHERS
    episodes_per_weather: int = 2
    noise: bool = True
    noise_period_s: float = 6.0
    resolution: tuple[int, int] = (88, 200)
    route_length_m: tuple[float, float] = (200.0, 500.0)
    seed: int = 0
    agent: str = "expert"
    agent_kwargs: dict = field(default_factory=dict)
    labeller: str = "expert"
    takeover_offset_m: float = 0.0
    takeover_s: float = 1.0
    semantic: bool = False
    noise_config: NoiseConfig = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "noise_config", NoiseConfig(period_s=self.noise_period_s, enabled=self.noise))
        finite(self.takeover_offset_m, "takeover_offset_m (--takeover-offset)", at_least=0.0)
        finite(self.takeover_s, "takeover_s (--takeover-hold)", at_least=0.0)

    @property
    def dagger(self) -> bool:
        """Whether another agent drives while the labeller labels."""
        return self.agent != self.labeller

    def to_json(self) -> dict:
        d = dataclasses.asdict(self)
        d.pop("noise_config")
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    def episodes(self) -> list[EpisodeSpec]:
        specs = []
        for town in self.towns:
            for vehicle in self.vehicles:
                for traffic in self.traffic:
                    for weather in self.weathers:
                        cond = f"{town}/{vehicle}/{traffic}/{weather}"
                        for k in range(self.episodes_per_weather):
                            specs.append(EpisodeSpec(len(specs), town, vehicle, traffic, weather,
                                                     condition_seed(self.seed, cond, k), k))
        return specs
