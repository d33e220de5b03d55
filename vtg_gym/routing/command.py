"""The high-level navigation command, as in the paper: turn left, turn right, keep straight.

The integer values are the branch indices of VTGNet and CILRS (0 left, 1 right, 2 straight).
"""

from __future__ import annotations

from enum import IntEnum


class Command(IntEnum):
    LEFT = 0
    RIGHT = 1
    STRAIGHT = 2

    @property
    def label(self) -> str:
        return {Command.LEFT: "turn left", Command.RIGHT: "turn right", Command.STRAIGHT: "keep straight"}[self]


COMMAND_NAMES = [c.name.lower() for c in Command]
