"""The high-level navigation command, as in the paper: turn left, turn right, keep straight.

The integer values are the branch indices of VTGNet and CILRS (0 left, 1 right, 2 straight).
"""

from __future__ import annotations

from enum import IntEnum


class Command(IntEnum):
    LEFT = 0
    RIGHT = 1
    STRAIGHT = 2


#: The commands' names by value ("left", "right", "straight"): ``info["command_name"]``, the state features.
COMMAND_NAMES = tuple(c.name.lower() for c in Command)
