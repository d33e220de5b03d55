"""The AddNoise benchmark's tasks (paper Table IV) and the episodes they expand to.

| task | vehicle | town | traffic |
|---|---|---|---|
| ``TrainingConditions-Empty`` / ``-Dynamic`` | car | Town01 | empty / dynamic |
| ``NewVehicle-Empty`` / ``-Dynamic`` | motorcycle | Town01 | empty / dynamic |
| ``NewVehicleTown-Empty`` / ``-Dynamic`` | motorcycle | Town02 | empty / dynamic |

Episode ``i`` of a task with ``N`` episodes drives in weather ``PAPER_WEATHERS[i * 5 // N]`` (12 per weather
for the paper's 60) from the reset seed ``SeedSequence([seed, crc32(task), i])``: the same for every
agent, and independent of which other tasks a run has.
"""

from __future__ import annotations

from dataclasses import dataclass

from vtg_gym.collect.plan import EpisodeSpec, condition_seed
from vtg_gym.weather.presets import PAPER_WEATHERS


@dataclass(frozen=True)
class Task:
    """One cell of Table IV: a condition the agent drives 60 episodes in."""

    name: str
    group: str  # Table IV column group
    town: str
    vehicle: str
    traffic: str


TASKS: dict[str, Task] = {t.name: t for t in (
    Task("TrainingConditions-Empty", "Training Conditions", "Town01", "car", "empty"),
    Task("TrainingConditions-Dynamic", "Training Conditions", "Town01", "car", "dynamic"),
    Task("NewVehicle-Empty", "New Vehicle", "Town01", "motorcycle", "empty"),
    Task("NewVehicle-Dynamic", "New Vehicle", "Town01", "motorcycle", "dynamic"),
    Task("NewVehicleTown-Empty", "New Vehicle & Town", "Town02", "motorcycle", "empty"),
    Task("NewVehicleTown-Dynamic", "New Vehicle & Town", "Town02", "motorcycle", "dynamic"),
)}
GROUPS = ("Training Conditions", "New Vehicle", "New Vehicle & Town")
#: Shorthands accepted by --tasks.
TASK_ALIASES = {"all": list(TASKS), "empty": [n for n in TASKS if n.endswith("-Empty")],
                "dynamic": [n for n in TASKS if n.endswith("-Dynamic")]}


def parse_tasks(names: list[str]) -> list[str]:
    """Task names (or aliases all/empty/dynamic) -> task names in Table IV order; ValueError on a bad one."""
    chosen: set[str] = set()
    for name in names:
        if name in TASK_ALIASES:
            chosen.update(TASK_ALIASES[name])
        elif name in TASKS:
            chosen.add(name)
        else:
            raise ValueError(f"unknown task {name!r}; valid tasks are {list(TASKS)} or {sorted(TASK_ALIASES)}")
    return [n for n in TASKS if n in chosen]


@dataclass(frozen=True)
class BenchmarkEpisode:
    """One benchmark episode: its task and the condition spec (weather, seed)."""

    task: str
    spec: EpisodeSpec

    @property
    def key(self) -> str:
        return f"{self.task}/{self.spec.index:04d}"


def task_episodes(task_name: str, episodes: int, seed: int) -> list[BenchmarkEpisode]:
    """The episodes of one task."""
    task = TASKS[task_name]
    weathers = list(PAPER_WEATHERS)
    out = []
    for i in range(episodes):
        weather = weathers[i * len(weathers) // episodes]
        spec = EpisodeSpec(i, task.town, task.vehicle, task.traffic, weather, condition_seed(seed, task_name, i), i)
        out.append(BenchmarkEpisode(task_name, spec))
    return out
