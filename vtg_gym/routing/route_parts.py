"""The part of the route a step lies in, by the command in force: a turn, the seconds after one, or
the straight.

One definition for the study of where agents fail (``python -m experiments.failure_place``) and for
training harder on turns (``python -m agents.train --turn-oversample``), so the samples a model is
trained harder on are the ones the study counts.

- ``left`` / ``right``: under a turn command (from ``command_distance_m`` before the junction to the
  end of its connector, ``vtg_gym.routing.route``);
- ``after turn``: under ``straight`` within ``after_turn_s`` of a turn command ending;
- ``straight``: the rest (lane following and straight through junctions).
"""

from __future__ import annotations

import numpy as np

from vtg_gym.routing.command import Command

PARTS = ("left", "right", "after turn", "straight")
#: The parts that belong to a turn.
TURN_PARTS = ("left", "right", "after turn")
AFTER_TURN_S = 3.0
"""Seconds of ``straight`` after a turn command ended that still count as leaving the turn [s]."""


def step_parts(time_s: np.ndarray, command: np.ndarray, after_turn_s: float = AFTER_TURN_S) -> np.ndarray:
    """[T] int: the part (an index into ``PARTS``) of every step, from its time [s] and command."""
    time_s, command = np.asarray(time_s, float), np.asarray(command)
    parts = np.full(len(time_s), PARTS.index("straight"))
    parts[command == Command.LEFT] = PARTS.index("left")
    parts[command == Command.RIGHT] = PARTS.index("right")
    last_turn = -np.inf
    for i in range(len(time_s)):
        if command[i] != Command.STRAIGHT:
            last_turn = time_s[i]
        elif time_s[i] - last_turn <= after_turn_s:
            parts[i] = PARTS.index("after turn")
    return parts


def turn_steps(time_s: np.ndarray, command: np.ndarray, after_turn_s: float = AFTER_TURN_S) -> np.ndarray:
    """[T] bool: the steps in a turn or within ``after_turn_s`` after one."""
    turn = [PARTS.index(p) for p in TURN_PARTS]
    return np.isin(step_parts(time_s, command, after_turn_s), turn)
