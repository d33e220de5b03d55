"""Classes of the ego vehicle's contacts."""

from __future__ import annotations

from enum import IntEnum


class CollisionClass(IntEnum):
    NONE = 0
    STATIC = 1  # lamps, poles, trees, fences, buildings
    VEHICLE = 2
    PEDESTRIAN = 3

    @property
    def label(self) -> str:
        return self.name.lower()


