"""How an episode ends: ``info["outcome"]`` on its last step, the benchmark's rows, the datasets' attrs.

``Outcome`` is a ``str`` enum, so ``info["outcome"] == Outcome.SUCCESS`` holds for the plain string
the env writes (``"success"``), and files keep plain strings. The order of the checks in the env's step:
a contact ends it as ``collision``; reaching the goal as ``success``; leaving the route by more than
``off_route_m`` as ``off_route``; the time limit truncates it as ``timeout``.
"""

from __future__ import annotations

from enum import Enum


class Outcome(str, Enum):
    SUCCESS = "success"
    COLLISION = "collision"
    TIMEOUT = "timeout"
    OFF_ROUTE = "off_route"

    def __str__(self) -> str:
        return self.value


#: Every outcome's string, in the enum's order.
OUTCOMES: tuple[str, ...] = tuple(o.value for o in Outcome)
#: The outcomes that are failures of driving (a timeout is a failure too, but not a crash).
CRASHES: tuple[str, ...] = (Outcome.COLLISION.value, Outcome.OFF_ROUTE.value)


def failure_class(episode: dict) -> str:
    """How a benchmark episode row (``episodes.csv``, ``ep_*.json``) ended, finer than its outcome: the
    collision class (``static``, ``vehicle``, ``pedestrian``) of a collision, else the outcome."""
    return episode["collision"] if episode["outcome"] == Outcome.COLLISION else episode["outcome"]
